"""Recorded CAN logs for the radar tests: frames written with python-can's own writer, so the
replay reads what a candump or a Vector tool would have written."""

from typing import Iterable, Tuple

import can


def write_log(path: str, timed_frames: Iterable[Tuple[float, int, bytes]],
              channel: str = "can0") -> int:
    """Write ``(timestamp_s, arbitration_id, data)`` frames with python-can's own writer (format
    by suffix: ``.log`` candump, ``.asc``, ``.blf``...). Returns the number written."""
    n = 0
    with can.Logger(path) as logger:
        for stamp, arb_id, data in timed_frames:
            logger.on_message_received(can.Message(timestamp=stamp, arbitration_id=arb_id,
                                                   data=data, is_extended_id=False,
                                                   channel=channel))
            n += 1
    return n
