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


def collect_until_restarted(process, timeout_s=30.0):
    """Collect from a :class:`~v2x_perception.link.link_process.LinkProcess` (as the RSU does every
    cycle) until its child, killed, has been restarted once; True if it was within ``timeout_s``."""
    deadline = time.monotonic() + timeout_s
    while process.restarts == 0 and time.monotonic() < deadline:
        try:
            process.collect()
        except RuntimeError:  # the dead child's answer; restarted after RESTART_DELAY_S
            time.sleep(0.05)
    return process.restarts == 1
