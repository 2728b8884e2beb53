"""Real data for the rostests: where ``../shared/data`` is, and 16 MB OccupancyGrids (Gmapping's
4000 x 4000 maps) sent and read as raw bytes; genpy's int8[] code would take seconds per map."""

import collections
import os
import struct

import numpy as np

#: A serialized OccupancyGrid's fields as :func:`parse_grid` reads them (``data``: (H, W) int8,
#: a view of the bytes).
RawGrid = collections.namedtuple("RawGrid", "frame_id stamp_ns resolution width height origin data")


def shared_data_dir():
    """``$V2X_SHARED_DATA``, else ``shared/data`` beside the repository (never inside it)."""
    if os.environ.get("V2X_SHARED_DATA"):
        return os.environ["V2X_SHARED_DATA"]
    import rospkg
    package = os.path.realpath(os.path.join(rospkg.RosPack().get_path("v2x_perception"), "package.xml"))
    return os.path.join(os.path.dirname(package), "..", "shared", "data")


def raw_occupancy_grid_class():
    """An OccupancyGrid class whose instances publish already serialized bytes as they are."""
    from nav_msgs.msg import OccupancyGrid

    class RawOccupancyGrid(OccupancyGrid):
        __slots__ = ["_raw"]
        _has_header = False  # keep rospy from rewriting header.seq in the raw bytes

        def __init__(self, raw):
            self._raw = raw

        def serialize(self, buff):
            buff.write(self._raw)

    return RawOccupancyGrid


def parse_grid(raw) -> RawGrid:
    """The fields of a serialized nav_msgs/OccupancyGrid (origin orientation ignored)."""
    _, secs, nsecs, n = struct.unpack_from("<IIII", raw, 0)
    frame = bytes(raw[16:16 + n]).decode()
    o = 16 + n + 8  # header, map_load_time
    res, width, height = struct.unpack_from("<fII", raw, o)
    ox, oy = struct.unpack_from("<dd", raw, o + 12)
    o += 12 + 56
    (count,) = struct.unpack_from("<I", raw, o)
    data = np.frombuffer(raw, dtype=np.int8, count=count, offset=o + 4).reshape(height, width)
    return RawGrid(frame, secs * 10 ** 9 + nsecs, res, width, height, (ox, oy), data)
