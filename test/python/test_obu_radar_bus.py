"""OBU radar section on a real python-can bus API (``virtual`` interface, in process) and on logs
written with python-can's own writers (pure, no ROS master)."""

import threading
import time

import can
import pytest

from v2x_perception.obu import ars408, can_io
from v2x_perception.obu.ars408 import CycleAssembler, ObjClass, SimObject, cycle_frames
from v2x_perception.testing.can_log import write_log

OBJECTS = [SimObject(9, 30.0, -2.0, -5.0, 0.5, ObjClass.PEDESTRIAN),
           SimObject(4, 12.0, 3.2, -1.0, 0.0, ObjClass.CAR)]


def _msg(arb_id, data, **kw):
    return can.Message(arbitration_id=arb_id, data=data, is_extended_id=False, **kw)


def test_virtual_bus_end_to_end():
    channel = "obu_test_%d" % id(object())
    tx = can.Bus(interface="virtual", channel=channel)
    rx = can.Bus(interface="virtual", channel=channel)
    cycles, problems = [], []
    got = threading.Event()

    def on_cycle(cycle):
        cycles.append(cycle)
        if len(cycles) >= 2:
            got.set()

    reader = can_io.RadarCanReader(CycleAssembler(), on_cycle, lambda k, d: problems.append(k))
    stop = threading.Event()
    thread = threading.Thread(target=reader.run_bus, args=(rx, stop, time.monotonic), daemon=True)
    thread.start()
    try:
        frames = cycle_frames(41, OBJECTS)
        # Noise a real bus carries: an error frame, a 29-bit id, a remote frame, a short frame.
        tx.send(can.Message(is_error_frame=True))
        tx.send(can.Message(arbitration_id=0x60B, is_extended_id=True, data=frames[1][1]))
        tx.send(_msg(0x60B, None, is_remote_frame=True, dlc=8))
        tx.send(_msg(0x60A, b"\x02"))
        # Generals of the cycle in reversed order: the join is by id.
        order = [frames[0], frames[2], frames[1]] + frames[3:]
        for arb_id, data in order:
            tx.send(_msg(arb_id, data))
        for arb_id, data in cycle_frames(43, OBJECTS[:1]):    # counter 42 lost
            tx.send(_msg(arb_id, data))
        assert got.wait(5.0), "no cycles from the virtual bus"
    finally:
        stop.set()
        thread.join(2.0)
        tx.shutdown()
        rx.shutdown()
    first, second = cycles[:2]
    assert first.complete and first.meas_counter == 41
    assert [o.obj_id for o in first.objects] == [4, 9]
    ped = first.objects[1]
    assert ped.general.dist_long_m == pytest.approx(30.0)
    assert ped.general.dist_lat_m == pytest.approx(-2.0)
    assert ped.general.vrel_long_mps == pytest.approx(-5.0)
    assert ped.extended.obj_class is ObjClass.PEDESTRIAN
    assert second.meas_counter == 43 and second.lost_cycles == 1
    assert reader.stats["error_frames"] == 1 and reader.stats["extended_ids"] == 1
    assert reader.stats["remote_frames"] == 1
    assert reader.assembler.stats["short_frames"] == 1


class _BrokenBus:
    """A bus whose recv fails twice (as socketcan does on ENETDOWN), then delivers a cycle."""

    def __init__(self, frames):
        self.calls = 0
        self.frames = list(frames)

    def recv(self, timeout=None):
        self.calls += 1
        if self.calls <= 2:
            raise can.CanOperationError("Network is down")
        if self.frames:
            arb_id, data = self.frames.pop(0)
            return _msg(arb_id, data)
        return None


def test_bus_errors_are_survived():
    cycles, problems = [], []
    stop = threading.Event()

    def on_cycle(c):
        cycles.append(c)
        stop.set()

    reader = can_io.RadarCanReader(CycleAssembler(), on_cycle, lambda k, d: problems.append(k))
    thread = threading.Thread(target=reader.run_bus,
                              args=(_BrokenBus(cycle_frames(1, OBJECTS)), stop, time.monotonic),
                              kwargs={"retry_s": 0.01}, daemon=True)
    thread.start()
    thread.join(5.0)
    assert not thread.is_alive() and len(cycles) == 1
    assert problems.count("bus_error") == 2 and reader.stats["bus_errors"] == 2


def _timed_frames(n_cycles, period_s=0.072, t0=1000.0):
    out = []
    for k in range(n_cycles):
        for i, (arb_id, data) in enumerate(cycle_frames(k, OBJECTS)):
            out.append((t0 + k * period_s + i * 2e-4, arb_id, data))
    return out


@pytest.mark.parametrize("suffix", [".log", ".asc", ".blf"])
def test_replay_log_written_by_python_can(tmp_path, suffix):
    path = str(tmp_path / ("radar" + suffix))
    frames = _timed_frames(5)
    assert write_log(path, frames) == len(frames)
    cycles = []
    reader = can_io.RadarCanReader(CycleAssembler(), cycles.append)
    clock = {"t": 50.0}

    def now():
        return clock["t"]

    def sleep(dt):
        clock["t"] += dt

    n = reader.run_replay(can_io.paced(can_io.read_log(path), 2.0, now, sleep, start_s=50.0))
    assert n == len(frames)
    assert [c.meas_counter for c in cycles] == [0, 1, 2, 3, 4]
    assert all(c.complete and c.lost_cycles == 0 for c in cycles)
    # Stamps are the log's timing mapped on the clock at twice the recorded speed.
    for k, c in enumerate(cycles):
        assert c.stamp_s == pytest.approx(50.0 + k * 0.072 / 2.0, abs=1e-6)
    assert clock["t"] == pytest.approx(50.0 + 4 * 0.072 / 2.0, abs=0.01)


def test_replay_as_fast_as_possible_and_message_sync(tmp_path):
    path = str(tmp_path / "radar.log")
    write_log(path, _timed_frames(3, period_s=0.02))
    cycles = []
    reader = can_io.RadarCanReader(CycleAssembler(), cycles.append)
    reader.run_replay(can_io.paced(can_io.read_log(path), 0.0, time.monotonic, time.sleep))
    assert len(cycles) == 3
    start = time.monotonic()
    # python-can's own MessageSync: the recorded speed on the wall clock.
    msgs = list(can.MessageSync(can_io.read_log(path), timestamps=True))
    assert len(msgs) == len(_timed_frames(3)) and time.monotonic() - start >= 0.035


def test_replay_stops_on_request():
    stop = threading.Event()
    stop.set()
    frames = [_msg(0x60A, b"\0\0\0\0", timestamp=1.0)]
    assert list(can_io.paced(frames, 1.0, time.monotonic, time.sleep, stop=stop)) == []


def test_log_ending_mid_cycle_publishes_it(tmp_path):
    path = str(tmp_path / "cut.log")
    frames = _timed_frames(1)[:-2]            # the last two 0x60D frames missing
    write_log(path, frames)
    cycles = []
    can_io.RadarCanReader(CycleAssembler(), cycles.append).run_replay(
        can_io.paced(can_io.read_log(path), 0.0, time.monotonic, time.sleep))
    assert len(cycles) == 1 and not cycles[0].complete and len(cycles[0].objects) == 2


def test_dlcs_survive_the_log_round_trip(tmp_path):
    path = str(tmp_path / "dlc.asc")
    write_log(path, _timed_frames(1))
    dlcs = {m.arbitration_id: m.dlc for m in can_io.read_log(path)}
    assert dlcs == {0x60A: 4, 0x60B: 8, 0x60C: 7, 0x60D: 8} == ars408.MIN_DLC


# --- issue 18 item 9: an unexpected exception restarts the reader (as RadarNode._run does) ---

class _RecordingEvent(threading.Event):
    """A real Event that records how long the supervisor waited on it (the back-off)."""

    def __init__(self):
        super().__init__()
        self.waits = []

    def wait(self, timeout=None):
        self.waits.append(timeout)
        return super().wait(timeout)


def test_unexpected_exception_restarts_the_bus_reader():
    channel = "obu_restart_%d" % id(object())
    tx = can.Bus(interface="virtual", channel=channel)
    rx = can.Bus(interface="virtual", channel=channel)
    cycles, crashes = [], []
    got = threading.Event()

    def on_cycle(cycle):
        if cycle.meas_counter == 1:
            raise RuntimeError("publish failed")         # not a CanError: escapes run_bus
        cycles.append(cycle)
        got.set()

    reader = can_io.RadarCanReader(CycleAssembler(), on_cycle)
    stop = _RecordingEvent()
    thread = threading.Thread(
        target=can_io.run_supervised,
        args=(lambda: reader.run_bus(rx, stop, time.monotonic), stop,
              lambda exc, n: crashes.append((type(exc).__name__, n)), 0.05), daemon=True)
    thread.start()
    try:
        for counter in (1, 2):
            for arb_id, data in cycle_frames(counter, OBJECTS):
                tx.send(_msg(arb_id, data))
        assert got.wait(10.0), "the reader did not survive the exception"
    finally:
        stop.set()
        thread.join(5.0)
        tx.shutdown()
        rx.shutdown()
    assert not thread.is_alive()
    assert [c.meas_counter for c in cycles] == [2]
    assert crashes == [("RuntimeError", 1)]
    assert 0.05 in stop.waits                               # backed off, no busy loop


def test_supervisor_backs_off_and_stops_and_reraises_fatal():
    stop = _RecordingEvent()
    crashes = []

    def always_fails():
        raise ValueError("boom")

    def on_crash(exc, n):
        crashes.append(n)
        if n == 3:
            stop.set()

    assert can_io.run_supervised(always_fails, stop, on_crash, backoff_s=0.0) == 3
    assert crashes == [1, 2, 3]
    assert stop.waits == [0.05, 0.05, 0.05]                 # clamped: never a busy loop

    class Fatal(Exception):
        pass

    def fatal():
        raise Fatal()

    with pytest.raises(Fatal):
        can_io.run_supervised(fatal, threading.Event(), lambda e, n: None, fatal=(Fatal,))
    assert can_io.run_supervised(lambda: None, threading.Event(), lambda e, n: None) == 0


def test_replay_resumes_after_an_exception(tmp_path):
    path = str(tmp_path / "resume.log")
    write_log(path, _timed_frames(5))
    seen = []

    def on_cycle(cycle):
        if cycle.meas_counter == 1:
            raise KeyError("bug")
        seen.append(cycle.meas_counter)

    reader = can_io.RadarCanReader(CycleAssembler(), on_cycle)
    frames = can_io.paced(can_io.read_log(path), 0.0, time.monotonic, time.sleep)
    restarts = can_io.run_supervised(lambda: reader.run_replay(frames), threading.Event(),
                                     lambda e, n: None, backoff_s=0.05)
    # The same iterator continues: nothing replayed twice, only the failed cycle missing.
    assert restarts == 1 and seen == [0, 2, 3, 4]
