"""Condition waits for tests: poll a predicate with a generous wall-clock timeout, never a fixed sleep."""
import time


def wait_for(predicate, timeout_s=30.0, poll_s=0.02):
    """Return True as soon as ``predicate()`` is true, False after ``timeout_s`` wall seconds."""
    deadline = time.monotonic() + timeout_s
    while True:
        if predicate():
            return True
        if time.monotonic() >= deadline:
            return False
        time.sleep(poll_s)
