"""Camera section geometry: sensor_msgs/Image <-> numpy, depth in a box, pinhole back-projection.

No ROS and no cv_bridge: the image functions take the Image message's fields (or any object
with them), so they are tested without a workspace.

Frames: pixels (u right, v down); the camera's *optical* frame (REP-103 "_optical" suffix:
x right, y down, z forward). A RealSense aligned depth image (``aligned_depth_to_color``) has the
colour image's size and intrinsics and holds Z-depth (along the optical axis), not range:
``16UC1`` in millimetres (``depth_scale_m`` = 0.001), ``32FC1`` in metres; 0 means no return.
"""

import dataclasses
from typing import Optional, Sequence, Tuple

import cv2
import numpy as np

#: encoding -> (numpy dtype, channels)
ENCODINGS = {"bgr8": (np.uint8, 3), "rgb8": (np.uint8, 3), "bgra8": (np.uint8, 4),
             "rgba8": (np.uint8, 4), "mono8": (np.uint8, 1), "8UC1": (np.uint8, 1),
             "mono16": (np.uint16, 1), "16UC1": (np.uint16, 1), "32FC1": (np.float32, 1)}


class ImageFormatError(ValueError):
    """An image whose encoding, size or buffer cannot be interpreted."""


def image_to_numpy(msg) -> np.ndarray:
    """A sensor_msgs/Image (or anything with its fields) as a numpy array (a copy).

    :raises ImageFormatError: unsupported encoding, or a buffer shorter than ``step * height``.
    """
    enc = msg.encoding
    if enc not in ENCODINGS:
        raise ImageFormatError("unsupported image encoding %r (supported: %s)"
                               % (enc, ", ".join(sorted(ENCODINGS))))
    dtype, channels = ENCODINGS[enc]
    dt = np.dtype(dtype).newbyteorder(">" if msg.is_bigendian else "<")
    row_bytes = msg.width * channels * dt.itemsize
    if msg.step < row_bytes or len(msg.data) < msg.step * msg.height:
        raise ImageFormatError("image %dx%d %s: step %d / %d data bytes too small"
                               % (msg.width, msg.height, enc, msg.step, len(msg.data)))
    buf = np.frombuffer(bytes(msg.data), dtype=np.uint8, count=msg.step * msg.height)
    rows = buf.reshape(msg.height, msg.step)[:, :row_bytes]
    arr = np.ascontiguousarray(rows).view(dt).reshape(msg.height, msg.width, channels)
    arr = arr.astype(dt.newbyteorder("="))
    return arr[:, :, 0] if channels == 1 else arr


def numpy_to_image_fields(array: np.ndarray, encoding: str) -> dict:
    """Fields of a sensor_msgs/Image for ``array`` (little-endian, packed rows)."""
    if encoding not in ENCODINGS:
        raise ImageFormatError("unsupported image encoding %r" % encoding)
    dtype, channels = ENCODINGS[encoding]
    arr = np.ascontiguousarray(array, dtype=np.dtype(dtype).newbyteorder("<"))
    if arr.ndim == 2:
        arr = arr[:, :, None]
    if arr.shape[2] != channels:
        raise ImageFormatError("%s needs %d channels, array has %d" % (encoding, channels,
                                                                       arr.shape[2]))
    h, w = arr.shape[:2]
    return {"height": h, "width": w, "encoding": encoding, "is_bigendian": 0,
            "step": w * channels * arr.dtype.itemsize, "data": arr.tobytes()}


def to_bgr8(array: np.ndarray, encoding: str) -> np.ndarray:
    """Colour or mono image -> HxWx3 uint8 BGR for the detectors."""
    if encoding == "bgr8":
        return array
    if encoding == "rgb8":
        return cv2.cvtColor(array, cv2.COLOR_RGB2BGR)
    if encoding == "bgra8":
        return cv2.cvtColor(array, cv2.COLOR_BGRA2BGR)
    if encoding == "rgba8":
        return cv2.cvtColor(array, cv2.COLOR_RGBA2BGR)
    if encoding in ("mono8", "8UC1"):
        return cv2.cvtColor(array, cv2.COLOR_GRAY2BGR)
    if encoding == "mono16":
        return cv2.cvtColor((array >> 8).astype(np.uint8), cv2.COLOR_GRAY2BGR)
    raise ImageFormatError("cannot run a detector on a %r image" % encoding)


def depth_to_meters(array: np.ndarray, encoding: str, depth_scale_m: float = 0.001) -> np.ndarray:
    """Depth image -> float32 metres, NaN where there is no return (0, NaN, inf)."""
    if encoding in ("16UC1", "mono16"):
        out = array.astype(np.float32) * np.float32(depth_scale_m)
    elif encoding == "32FC1":
        out = array.astype(np.float32, copy=True)
    else:
        raise ImageFormatError("depth image must be 16UC1 or 32FC1, got %r" % encoding)
    out[~np.isfinite(out) | (out <= 0.0)] = np.nan
    return out


def median_depth_in_box(depth_m: np.ndarray, box: Tuple[float, float, float, float],
                        shrink: float = 0.5, min_valid_fraction: float = 0.1,
                        max_depth_m: float = float("inf")) -> float:
    """Median valid depth [m] in the central part of a box (NaN when too few returns).

    :param box: (x, y, w, h) [px] in the depth image.
    :param shrink: fraction of the box's width and height kept around its centre: a person's box
        is mostly background at its edges.
    """
    x, y, w, h = box
    cx, cy = x + w / 2.0, y + h / 2.0
    hw, hh = max(w * shrink / 2.0, 0.5), max(h * shrink / 2.0, 0.5)
    rows, cols = depth_m.shape[:2]
    r0, r1 = int(max(np.floor(cy - hh), 0)), int(min(np.ceil(cy + hh), rows))
    c0, c1 = int(max(np.floor(cx - hw), 0)), int(min(np.ceil(cx + hw), cols))
    if r1 <= r0 or c1 <= c0:
        return float("nan")
    patch = depth_m[r0:r1, c0:c1]
    valid = patch[np.isfinite(patch) & (patch <= max_depth_m)]
    if valid.size < max(1, min_valid_fraction * patch.size):
        return float("nan")
    return float(np.median(valid))


@dataclasses.dataclass
class PinholeCamera:
    """Pinhole model from CameraInfo: ``K`` (3x3 row-major) and optional distortion ``D``."""

    fx: float
    fy: float
    cx: float
    cy: float
    width: int = 0
    height: int = 0
    distortion: Optional[np.ndarray] = None

    @classmethod
    def from_camera_info(cls, info) -> "PinholeCamera":
        """From a sensor_msgs/CameraInfo (``K``; ``D`` used if non-zero, plumb_bob/rational)."""
        k = np.asarray(info.K, dtype=float).reshape(3, 3)
        if not (k[0, 0] > 0 and k[1, 1] > 0):
            raise ValueError("CameraInfo K has no focal length (uncalibrated camera?)")
        d = np.asarray(getattr(info, "D", ()) or (), dtype=float)
        return cls(k[0, 0], k[1, 1], k[0, 2], k[1, 2], int(info.width), int(info.height),
                   d if d.size and np.any(d != 0) else None)

    @property
    def matrix(self) -> np.ndarray:
        return np.array([[self.fx, 0, self.cx], [0, self.fy, self.cy], [0, 0, 1.0]])

    def back_project(self, u: float, v: float, depth_m: float) -> np.ndarray:
        """Pixel (u, v) with Z-depth -> (x, y, z) [m] in the optical frame."""
        if self.distortion is not None:
            pts = cv2.undistortPoints(np.array([[[u, v]]], dtype=np.float64), self.matrix,
                                      self.distortion)
            xn, yn = pts[0, 0]
        else:
            xn, yn = (u - self.cx) / self.fx, (v - self.cy) / self.fy
        return np.array([xn * depth_m, yn * depth_m, depth_m])

    def project(self, point_optical: Sequence[float]) -> Tuple[float, float]:
        """(x, y, z) in the optical frame -> pixel (u, v) (no distortion)."""
        x, y, z = point_optical
        return self.fx * x / z + self.cx, self.fy * y / z + self.cy

    def scaled(self, width: int, height: int) -> "PinholeCamera":
        """The same camera at another resolution (e.g. a depth image of a different size)."""
        sx, sy = width / float(self.width), height / float(self.height)
        return PinholeCamera(self.fx * sx, self.fy * sy, self.cx * sx, self.cy * sy, width,
                             height, self.distortion)
