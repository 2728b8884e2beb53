"""CAN input for the radar section: any python-can bus, or a recorded log replayed in time.

ROS-free (python-can only); the rospy node supplies the clock. Live buses: any python-can
interface (``socketcan`` on the car, ``virtual`` in tests, ``pcan``, ``kvaser``...). Logs: every
format :class:`can.LogReader` reads (candump ``.log``, Vector ``.asc``, ``.blf``, ``.csv``...).
"""

import math
import threading
from typing import Callable, Iterable, Iterator, Optional, Tuple, Type

import can

from v2x_perception.obu.ars408 import CycleAssembler, RadarCycle


def open_bus(interface: str, channel: str, bitrate: int = 0, **kwargs) -> can.BusABC:
    """Open a python-can bus; ``bitrate`` <= 0 leaves the interface's own setting (socketcan
    takes it from ``ip link``)."""
    if bitrate and bitrate > 0:
        kwargs["bitrate"] = int(bitrate)
    return can.Bus(interface=interface, channel=channel, **kwargs)


def read_log(path: str) -> Iterator[can.Message]:
    """Messages of a recorded CAN log, in file order (format chosen by the file suffix)."""
    return iter(can.LogReader(path))


def paced(messages: Iterable[can.Message], rate: float, now: Callable[[], float],
          sleep: Callable[[float], None], start_s: Optional[float] = None,
          stop: Optional[threading.Event] = None) -> Iterator[Tuple[can.Message, float]]:
    """Replay messages against an arbitrary clock (the ROS clock, so simulated time works).

    :param rate: 1.0 = recorded speed, 2.0 = twice as fast, <= 0 = as fast as possible.
    :param now: current time [s] of the clock to pace against.
    :param sleep: sleeps about the given duration [s] on that clock.
    :param start_s: clock time at which the log's first frame plays (default: the time of the
        first message's arrival here).
    :yields: ``(message, play_time_s)``: the log timestamp mapped onto the clock,
        ``start_s + (t - t_first) / rate`` (or ``now()`` when ``rate`` <= 0).
    """
    t_first = None
    for msg in messages:
        if stop is not None and stop.is_set():
            return
        if rate <= 0:
            yield msg, now()
            continue
        if t_first is None:
            t_first = msg.timestamp
            if start_s is None:
                start_s = now()
        play = start_s + (msg.timestamp - t_first) / rate
        # Sleep in slices: a simulated clock may pause, and a stop request must be seen.
        while True:
            wait = play - now()
            if wait <= 0 or (stop is not None and stop.is_set()):
                break
            sleep(min(wait, 0.05))
        yield msg, play


class RadarCanReader:
    """Feeds CAN messages to a :class:`CycleAssembler` and reports finished cycles.

    :param assembler: the cycle assembler.
    :param on_cycle: ``on_cycle(cycle)`` for every cycle the assembler closes.
    :param on_problem: ``on_problem(kind, detail)`` for bus errors and frames dropped here.
    """

    def __init__(self, assembler: CycleAssembler, on_cycle: Callable[[RadarCycle], None],
                 on_problem: Callable[[str, str], None] = lambda kind, detail: None):
        self.assembler = assembler
        self._on_cycle = on_cycle
        self._on_problem = on_problem
        self.stats = {"error_frames": 0, "remote_frames": 0, "extended_ids": 0, "bus_errors": 0}

    def process(self, msg: can.Message, stamp_s: float) -> None:
        """One message at ``stamp_s`` [s]: error/remote/29-bit frames are dropped (the ARS408
        sends 11-bit data frames only)."""
        if msg.is_error_frame:
            self.stats["error_frames"] += 1
            self._on_problem("error_frame", "CAN error frame received")
            return
        if msg.is_remote_frame:
            self.stats["remote_frames"] += 1
            return
        if msg.is_extended_id:
            self.stats["extended_ids"] += 1
            return
        for cycle in self.assembler.feed(msg.arbitration_id, bytes(msg.data[:msg.dlc]), stamp_s):
            self._on_cycle(cycle)

    def flush(self, now_s: float, timeout_s: float) -> None:
        for cycle in self.assembler.flush(now_s, timeout_s):
            self._on_cycle(cycle)

    def run_bus(self, bus: can.BusABC, stop: threading.Event, now: Callable[[], float],
                recv_timeout_s: float = 0.05, cycle_timeout_s: float = 0.2,
                retry_s: float = 1.0) -> None:
        """Read ``bus`` until ``stop`` is set; a bus error is reported and retried, never fatal.

        :param now: clock that stamps the frames [s] (the ROS clock in the node).
        """
        while not stop.is_set():
            try:
                msg = bus.recv(timeout=recv_timeout_s)
            except (can.CanError, OSError, ValueError) as exc:
                self.stats["bus_errors"] += 1
                self._on_problem("bus_error", "%s: %s" % (type(exc).__name__, exc))
                stop.wait(retry_s)
                continue
            if msg is None:
                self.flush(now(), cycle_timeout_s)
                continue
            self.process(msg, now())

    def run_replay(self, frames: Iterable[Tuple[can.Message, float]]) -> int:
        """Process ``(message, stamp_s)`` pairs (from :func:`paced`); returns the frame count."""
        n = 0
        last = None
        for msg, stamp in frames:
            self.process(msg, stamp)
            last = stamp
            n += 1
        # The log ended: publish what is left (also after a resumed run that got no frames).
        self.flush(math.inf, 0.0)
        return n


def run_supervised(target: Callable[[], None], stop: threading.Event,
                   on_crash: Callable[[BaseException, int], None], backoff_s: float = 1.0,
                   fatal: Tuple[Type[BaseException], ...] = ()) -> int:
    """Run ``target()`` until it returns or ``stop`` is set; restart it after any exception.

    One unexpected exception (a bug, a driver raising an unlisted type, a publish failing) must
    not end a reader thread for good. Each crash calls ``on_crash(exc, restarts_so_far)`` and
    then waits ``backoff_s`` on ``stop`` (at least 0.05 s: never a busy loop; a stop request ends
    the wait at once). Exceptions of the ``fatal`` types (e.g. rospy's ROSInterruptException at
    shutdown) are re-raised. Returns the number of restarts.
    """
    backoff_s = max(float(backoff_s), 0.05)
    restarts = 0
    while not stop.is_set():
        try:
            target()
            return restarts
        except fatal:
            raise
        except Exception as exc:      # noqa: BLE001 - the point is to survive anything
            restarts += 1
            on_crash(exc, restarts)
            stop.wait(backoff_s)
    return restarts
