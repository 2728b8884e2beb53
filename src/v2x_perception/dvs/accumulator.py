"""Events -> event image: per-pixel ON and OFF counts over a time window or with decay."""

import collections
from typing import Optional, Tuple

import numpy as np

from v2x_perception.dvs.event_model import Events


class EventAccumulator:
    """Per-pixel ON/OFF event counts of a ``width_px`` x ``height_px`` sensor.

    ``window_s`` > 0 and ``decay_time_s`` == 0: the counts of the events of the last ``window_s``
    (relative to the newest time passed to :meth:`add` or :meth:`counts`); ``decay_time_s`` > 0:
    every event weighs ``exp(-(now - t) / decay_time_s)`` (``window_s`` then only bounds the
    memory: older events weigh 0). Events outside the sensor are dropped and counted in
    :attr:`dropped_out_of_bounds`.
    """

    def __init__(self, width_px: int, height_px: int, window_s: float = 0.1,
                 decay_time_s: float = 0.0):
        if width_px <= 0 or height_px <= 0:
            raise ValueError("sensor size must be > 0, got %dx%d" % (width_px, height_px))
        if not window_s > 0.0:
            raise ValueError("window_s must be > 0, got %r" % window_s)
        if not decay_time_s >= 0.0:
            raise ValueError("decay_time_s must be >= 0, got %r" % decay_time_s)
        self.width_px, self.height_px = int(width_px), int(height_px)
        self.window_s, self.decay_time_s = float(window_s), float(decay_time_s)
        self._batches = collections.deque()   # (t_s, flat pixel index, polarity)
        self.now_s: Optional[float] = None
        self.dropped_out_of_bounds = 0

    def clear(self) -> None:
        self._batches.clear()
        self.now_s = None

    def add(self, events: Events, now_s: Optional[float] = None) -> None:
        """Adds a batch; ``now_s`` (default: the newest event) advances the window."""
        inside = (events.x < self.width_px) & (events.y < self.height_px)
        self.dropped_out_of_bounds += int(inside.size - np.count_nonzero(inside))
        if np.any(inside):
            flat = events.y[inside].astype(np.int64) * self.width_px + events.x[inside]
            self._batches.append((events.t_s[inside].astype(np.float64), flat,
                                  events.polarity[inside].astype(bool)))
        newest = now_s if now_s is not None else (float(events.t_s.max()) if len(events) else None)
        if newest is not None:
            self.now_s = newest if self.now_s is None else max(self.now_s, newest)
        self._expire()

    def _expire(self) -> None:
        if self.now_s is None:
            return
        while self._batches and self._batches[0][0].size and \
                self._batches[0][0].max() < self.now_s - self.window_s:
            self._batches.popleft()

    def counts(self, now_s: Optional[float] = None) -> Tuple[np.ndarray, np.ndarray]:
        """(ON, OFF) as HxW float64 arrays: event counts (window) or decayed weights."""
        if now_s is not None:
            self.now_s = now_s if self.now_s is None else max(self.now_s, now_s)
            self._expire()
        size = self.width_px * self.height_px
        on, off = np.zeros(size), np.zeros(size)
        now = self.now_s
        for t, flat, pol in self._batches:
            age = now - t
            keep = (age <= self.window_s) & (age >= -1e-9)
            if self.decay_time_s > 0.0:
                w = np.where(keep, np.exp(-np.maximum(age, 0.0) / self.decay_time_s), 0.0)
            else:
                w = keep.astype(np.float64)
            on += np.bincount(flat[pol], weights=w[pol], minlength=size)
            off += np.bincount(flat[~pol], weights=w[~pol], minlength=size)
        shape = (self.height_px, self.width_px)
        return on.reshape(shape), off.reshape(shape)


def render_event_image(on: np.ndarray, off: np.ndarray, saturation_count: float = 2.0,
                       background: Optional[np.ndarray] = None) -> np.ndarray:
    """HxWx3 uint8 BGR: ON events blue, OFF events red (Carla's DVS colours), brightness
    proportional to the count up to ``saturation_count`` events; black where nothing fired, or a
    dimmed grey ``background`` frame (HxW uint8) if given."""
    h, w = on.shape
    if background is not None:
        img = np.repeat((np.asarray(background, np.float32) * 0.35)[:, :, None], 3, axis=2)
    else:
        img = np.zeros((h, w, 3), np.float32)
    a_on = np.clip(on / saturation_count, 0.0, 1.0)
    a_off = np.clip(off / saturation_count, 0.0, 1.0)
    fired = (a_on + a_off) > 0
    img[fired] *= (1.0 - np.maximum(a_on, a_off)[fired])[:, None]
    img[:, :, 0] += 255.0 * a_on
    img[:, :, 2] += 255.0 * a_off
    return np.clip(img, 0, 255).astype(np.uint8)
