"""Event camera model: events from consecutive frames by log-intensity change.

Like a DVS pixel (Lichtsteiner et al. 2008; the model of ESIM and of Carla's
``sensor.camera.dvs``), every pixel keeps a reference log intensity ``L_ref``. When the current
log intensity ``L = log(I + log_eps)`` (I in [0, 1]) differs from it by at least the contrast
threshold C, the pixel fires ``floor(|L - L_ref| / C)`` events of that polarity (ON for a rise,
OFF for a fall) and ``L_ref`` moves by that many thresholds towards ``L``: the residual below one
threshold is kept, so slow changes still fire once they add up. The first frame only sets the
references. Event times are spread linearly between the two frame stamps (the k-th of n events of
a pixel at the moment the brightness ramp crossed its k-th threshold), as Carla does.
"""

import dataclasses
from typing import Optional

import numpy as np


@dataclasses.dataclass(frozen=True)
class EventCameraOptions:
    """Parameters of :class:`EventCamera` (defaults as Carla's DVS where Carla has one)."""

    #: log-intensity step of an ON event (Carla ``positive_threshold``, 0.3) [log units]
    positive_threshold: float = 0.3
    #: log-intensity step of an OFF event (Carla ``negative_threshold``, 0.3) [log units]
    negative_threshold: float = 0.3
    #: offset in log(I + eps) for I in [0, 1]; keeps black pixels finite (Carla ``log_eps``)
    log_eps: float = 0.001
    #: a pixel that fired stays silent this long (Carla ``refractory_period_ns``) [s]
    refractory_period_s: float = 0.0
    #: at most this many events per pixel and frame pair (a cut, not a model) [events]
    max_events_per_pixel: int = 16

    def validated(self) -> "EventCameraOptions":
        """``self``, or ValueError naming the bad field."""
        for name in ("positive_threshold", "negative_threshold", "log_eps"):
            value = getattr(self, name)
            if not np.isfinite(value) or value <= 0.0:
                raise ValueError("%s must be > 0, got %r" % (name, value))
        if not np.isfinite(self.refractory_period_s) or self.refractory_period_s < 0.0:
            raise ValueError("refractory_period_s must be >= 0, got %r" % self.refractory_period_s)
        if self.max_events_per_pixel < 1:
            raise ValueError("max_events_per_pixel must be >= 1, got %r"
                             % self.max_events_per_pixel)
        return self


@dataclasses.dataclass
class Events:
    """A batch of events, one entry per event: pixel (x right, y down), time [s], polarity."""

    x: np.ndarray         #: uint16 [px]
    y: np.ndarray         #: uint16 [px]
    t_s: np.ndarray       #: float64 [s]
    polarity: np.ndarray  #: bool, True = ON (brighter)

    @classmethod
    def empty(cls) -> "Events":
        return cls(np.zeros(0, np.uint16), np.zeros(0, np.uint16), np.zeros(0, np.float64),
                   np.zeros(0, bool))

    def __len__(self) -> int:
        return int(self.x.size)

    @property
    def on_count(self) -> int:
        return int(np.count_nonzero(self.polarity))

    @property
    def off_count(self) -> int:
        return len(self) - self.on_count


def to_intensity(frame: np.ndarray) -> np.ndarray:
    """A frame as float intensity in [0, 1]: uint8/uint16 scaled, float taken as is, colour
    (HxWx3, BGR order) converted with the ITU-R BT.601 luma weights."""
    arr = np.asarray(frame)
    if arr.ndim == 3:
        if arr.shape[2] not in (3, 4):
            raise ValueError("a colour frame needs 3 or 4 channels, got %d" % arr.shape[2])
        arr = arr[:, :, :3].astype(np.float32) @ np.array([0.114, 0.587, 0.299], np.float32)
        scale = 255.0 if frame.dtype == np.uint8 else (65535.0 if frame.dtype == np.uint16 else 1.0)
        return arr / scale
    if arr.ndim != 2:
        raise ValueError("a frame must be HxW or HxWx3, got shape %s" % (arr.shape,))
    if arr.dtype == np.uint8:
        return arr.astype(np.float32) / 255.0
    if arr.dtype == np.uint16:
        return arr.astype(np.float32) / 65535.0
    return arr.astype(np.float32)


class EventCamera:
    """Feed frames in time order with :meth:`process`; each call returns the events since the
    previous frame. A frame of another size, or a stamp not after the last one, restarts the
    model (references set from that frame, no events)."""

    def __init__(self, options: EventCameraOptions = EventCameraOptions()):
        self.options = options.validated()
        self.reference_log: Optional[np.ndarray] = None  #: HxW float32 [log units]
        self._last_fire_s: Optional[np.ndarray] = None
        self._last_stamp_s: Optional[float] = None

    @property
    def last_stamp_s(self) -> Optional[float]:
        """Stamp of the last frame processed [s] (None before the first)."""
        return self._last_stamp_s

    @property
    def shape(self):
        return None if self.reference_log is None else self.reference_log.shape

    def reset(self) -> None:
        self.reference_log = None
        self._last_fire_s = None
        self._last_stamp_s = None

    def log_intensity(self, frame: np.ndarray) -> np.ndarray:
        return np.log(to_intensity(frame) + np.float32(self.options.log_eps))

    def process(self, frame: np.ndarray, stamp_s: float) -> Events:
        """Events between the previous frame and ``frame`` taken at ``stamp_s`` [s]."""
        log_i = self.log_intensity(frame)
        if not np.isfinite(stamp_s):
            raise ValueError("frame stamp must be finite, got %r" % stamp_s)
        if (self.reference_log is None or log_i.shape != self.reference_log.shape
                or stamp_s <= self._last_stamp_s):
            self.reference_log = log_i
            self._last_fire_s = np.full(log_i.shape, -np.inf)
            self._last_stamp_s = float(stamp_s)
            return Events.empty()
        opt = self.options
        t0 = self._last_stamp_s
        diff = log_i - self.reference_log
        n_on = np.floor(diff / opt.positive_threshold)
        n_off = np.floor(-diff / opt.negative_threshold)
        count = np.where(diff > 0, n_on, n_off).clip(0, opt.max_events_per_pixel).astype(np.int64)
        if opt.refractory_period_s > 0.0:
            count[stamp_s - self._last_fire_s < opt.refractory_period_s] = 0
        ys, xs = np.nonzero(count)
        if xs.size == 0:
            self._last_stamp_s = float(stamp_s)
            return Events.empty()
        n = count[ys, xs]
        d = diff[ys, xs]
        positive = d > 0
        step = np.where(positive, opt.positive_threshold, -opt.negative_threshold)
        # The reference moves by whole thresholds; the residual stays for the next frame.
        self.reference_log[ys, xs] += (n * step).astype(np.float32)
        self._last_fire_s[ys, xs] = stamp_s
        # k-th event of a pixel (k = 1..n) when the linear ramp from L_ref to L crossed k * C.
        reps = np.repeat(np.arange(xs.size), n)
        k = np.arange(reps.size) - np.repeat(np.cumsum(n) - n, n) + 1
        frac = (k * np.abs(step[reps])) / np.abs(d[reps])
        t = t0 + np.minimum(frac, 1.0) * (stamp_s - t0)
        order = np.argsort(t, kind="stable")
        self._last_stamp_s = float(stamp_s)
        return Events(x=xs[reps][order].astype(np.uint16), y=ys[reps][order].astype(np.uint16),
                      t_s=t[order], polarity=positive[reps][order])
