"""sensor_msgs/PointCloud2 <-> numpy structured arrays, without ROS.

``pointcloud2_fields(array)`` gives the (name, offset, datatype, count) of each PointField and
``point_step``; ``structured_from_pointcloud2(msg)`` reads any object with PointCloud2's fields
(``fields``, ``point_step``, ``width``, ``height``, ``is_bigendian``, ``data``). The
PointField datatype constants are sensor_msgs' (INT8 = 1 ... FLOAT64 = 8).
"""

from typing import List, Tuple

import numpy as np

INT8, UINT8, INT16, UINT16, INT32, UINT32, FLOAT32, FLOAT64 = range(1, 9)
#: PointField datatype -> numpy type
DATATYPES = {INT8: np.int8, UINT8: np.uint8, INT16: np.int16, UINT16: np.uint16,
             INT32: np.int32, UINT32: np.uint32, FLOAT32: np.float32, FLOAT64: np.float64}
_NUMPY_TO_DATATYPE = {np.dtype(v): k for k, v in DATATYPES.items()}


class PointCloudFormatError(ValueError):
    """A cloud whose fields or buffer cannot be interpreted."""


def pointcloud2_fields(array: np.ndarray) -> Tuple[List[Tuple[str, int, int, int]], int]:
    """PointFields as (name, offset, datatype, count) and the point step [bytes] of a
    structured array (its own byte layout, packed or padded; bool fields are sent as UINT8)."""
    fields = []
    for name in array.dtype.names:
        dt, offset = array.dtype.fields[name][:2]
        base = np.dtype(np.uint8) if dt.base == np.bool_ else dt.base.newbyteorder("=")
        if base not in _NUMPY_TO_DATATYPE:
            raise PointCloudFormatError("field %r: no PointField type for %s" % (name, dt))
        count = int(np.prod(dt.shape)) if dt.shape else 1
        fields.append((name, int(offset), _NUMPY_TO_DATATYPE[base], count))
    return fields, int(array.dtype.itemsize)


def structured_from_pointcloud2(msg, required=()) -> np.ndarray:
    """The points of a PointCloud2 as a structured array (one element per point, native byte
    order, padding dropped). ``required`` field names must be present.

    :raises PointCloudFormatError: unknown datatypes, fields beyond the point step, a short
        buffer or a missing required field.
    """
    names, formats, offsets = [], [], []
    for f in msg.fields:
        if f.datatype not in DATATYPES:
            raise PointCloudFormatError("field %r has unknown datatype %d" % (f.name, f.datatype))
        dt = np.dtype(DATATYPES[f.datatype]).newbyteorder(">" if msg.is_bigendian else "<")
        if f.count > 1:
            dt = np.dtype((dt, (f.count,)))
        if f.offset + dt.itemsize > msg.point_step:
            raise PointCloudFormatError("field %r (offset %d, %d bytes) exceeds point_step %d"
                                        % (f.name, f.offset, dt.itemsize, msg.point_step))
        names.append(f.name)
        formats.append(dt)
        offsets.append(f.offset)
    missing = [n for n in required if n not in names]
    if missing:
        raise PointCloudFormatError("cloud lacks field(s) %s (has %s)"
                                    % (", ".join(missing), ", ".join(names) or "none"))
    n_points = int(msg.width) * int(msg.height)
    if msg.height > 1 and msg.row_step != msg.width * msg.point_step:
        raise PointCloudFormatError("row padding (row_step %d != width %d x point_step %d) is "
                                    "not supported" % (msg.row_step, msg.width, msg.point_step))
    if len(msg.data) < n_points * msg.point_step:
        raise PointCloudFormatError("cloud of %d points x %d bytes has only %d data bytes"
                                    % (n_points, msg.point_step, len(msg.data)))
    dtype = np.dtype({"names": names, "formats": formats, "offsets": offsets,
                      "itemsize": msg.point_step})
    raw = np.frombuffer(bytes(msg.data), dtype=dtype, count=n_points)
    out_dtype = np.dtype([(n, f.newbyteorder("=") if f.shape == () else
                           np.dtype((f.base.newbyteorder("="), f.shape)))
                          for n, f in zip(names, formats)])
    out = np.empty(n_points, out_dtype)
    for n in names:
        out[n] = raw[n]
    return out
