"""Real rviz on a virtual screen, for GUI tests: Xvfb, rviz, screenshots, costmap colour classes.

* :class:`VirtualScreen` -- an ``Xvfb`` server on a free display (``-displayfd``), killed on close.
* :class:`RvizProcess` -- ``rviz -d CONFIG`` on that screen with software GL
  (``LIBGL_ALWAYS_SOFTWARE=1``), its output captured, stopped on close.
* :func:`screenshot` -- ``xwd -root -screen -silent | convert xwd:- ppm:-`` decoded to an
  ``(H, W, 3)`` ``uint8`` array; :func:`save_png` writes one as PNG (ImageMagick).
* :func:`classify` -- per pixel colour class of rviz's "costmap" colour scheme, by hue and
  saturation, so the classes hold for any display alpha over a grey background.
* :func:`missing_tools` -- which of rviz, Xvfb, xwd, convert are not installed.

rviz's costmap palette (``map_display.cpp``, measured on screen at display alpha 1 under software
GL, exact to the unit): 0 -> transparent (background), 20 -> (51, 0, 204) blue, 40 -> (102, 0, 153)
purple, 70 -> (178, 0, 77) red, 100 -> (255, 0, 255) pink, -1 -> (112, 137, 134) teal-grey. At
alpha a over a grey background g each channel becomes a c + (1 - a) g: hue is unchanged, saturation
drops; hence classes by hue.

No rospy here: the helpers work without a master (rviz itself needs one to start).
"""

import os
import select
import shutil
import signal
import subprocess
import tempfile
import time

import numpy as np

__all__ = ["VirtualScreen", "RvizProcess", "screenshot", "save_png", "decode_ppm", "classify",
           "class_counts", "missing_tools", "MEASURED_RGB", "BAND_CLASS", "CLASS_NAMES",
           "rviz_log_problems"]

#: Tools a GUI test needs, by executable name.
REQUIRED_TOOLS = ("rviz", "Xvfb", "xwd", "convert")

#: Screen colour of each Table 1 value in rviz's costmap scheme at display alpha 1 (measured with
#: rviz 1.14.19, Mesa llvmpipe, Xvfb 24 bit). 0 is transparent: the background shows.
MEASURED_RGB = {20: (51, 0, 204), 40: (102, 0, 153), 70: (178, 0, 77), 100: (255, 0, 255),
                -1: (112, 137, 134)}

#: Colour class expected for each Table 1 value (0: the background, see :func:`classify`).
BAND_CLASS = {20: "blue", 40: "purple", 70: "red", 100: "pink", -1: "teal-grey", 0: "background"}

#: Class names, in label order (label k of :func:`classify` is ``CLASS_NAMES[k]``).
CLASS_NAMES = ("other", "blue", "purple", "red", "pink", "teal-grey", "background")

# Hue windows [deg] of the saturated classes; the palette hues are 255, 280, 300 and 333 deg
# (preserved under blending with grey), so the windows leave about 8 deg either side.
_HUE_WINDOWS = {"blue": (240.0, 268.0), "purple": (272.0, 290.0), "pink": (292.0, 310.0),
                "red": (322.0, 345.0)}
_SATURATED_MIN = 0.5          # palette colours at alpha 0.5 over grey 48 still exceed 0.75
_TEAL_HUE = (160.0, 190.0)    # -1: 173 deg
_TEAL_SATURATION = (0.08, 0.35)  # 0.18 at alpha 1, 0.15 at alpha 0.7 over grey 48; greys < 0.05
_MIN_VALUE = 40               # darker pixels carry too little colour to classify


def missing_tools():
    """Names of :data:`REQUIRED_TOOLS` not found on ``PATH``."""
    return [tool for tool in REQUIRED_TOOLS if shutil.which(tool) is None]


def _hsv(rgb):
    """Hue [deg, 0..360), saturation [0..1] and value [0..255] of an ``(..., 3)`` uint8 array."""
    c = rgb.astype(np.float32)
    r, g, b = c[..., 0], c[..., 1], c[..., 2]
    mx = c.max(axis=-1)
    mn = c.min(axis=-1)
    d = mx - mn
    safe = np.where(d > 0, d, 1.0)
    hue = np.where(mx == r, ((g - b) / safe) % 6.0,
                   np.where(mx == g, (b - r) / safe + 2.0, (r - g) / safe + 4.0)) * 60.0
    hue = np.where(d > 0, hue, 0.0)
    saturation = np.where(mx > 0, d / np.where(mx > 0, mx, 1.0), 0.0)
    return hue, saturation, mx


def classify(rgb, background=None, background_tolerance=6):
    """Colour class label of every pixel (index into :data:`CLASS_NAMES`).

    :param rgb: ``(..., 3)`` uint8 array.
    :param background: optional RGB of the render background; pixels within
        ``background_tolerance`` of it on every channel are ``background`` (a 0 cell: transparent).
    """
    rgb = np.asarray(rgb, dtype=np.uint8)
    hue, sat, value = _hsv(rgb)
    labels = np.zeros(rgb.shape[:-1], dtype=np.uint8)
    bright = value >= _MIN_VALUE
    saturated = bright & (sat >= _SATURATED_MIN)
    for name, (lo, hi) in _HUE_WINDOWS.items():
        labels[saturated & (hue >= lo) & (hue <= hi)] = CLASS_NAMES.index(name)
    teal = (bright & (sat >= _TEAL_SATURATION[0]) & (sat <= _TEAL_SATURATION[1])
            & (hue >= _TEAL_HUE[0]) & (hue <= _TEAL_HUE[1]))
    labels[teal] = CLASS_NAMES.index("teal-grey")
    if background is not None:
        diff = np.abs(rgb.astype(np.int16) - np.asarray(background, dtype=np.int16))
        labels[(diff <= background_tolerance).all(axis=-1)] = CLASS_NAMES.index("background")
    return labels


def class_counts(labels):
    """``{class name: pixel count}`` of a label array."""
    counts = np.bincount(labels.ravel(), minlength=len(CLASS_NAMES))
    return {name: int(counts[k]) for k, name in enumerate(CLASS_NAMES)}


# --- screenshots --------------------------------------------------------------------------------

def decode_ppm(data):
    """``(H, W, 3)`` uint8 array of a binary PPM (P6, maxval 255) byte string."""
    fields, pos = [], 0
    while len(fields) < 4:
        while data[pos:pos + 1].isspace():
            pos += 1
        if data[pos:pos + 1] == b"#":
            pos = data.index(b"\n", pos) + 1
            continue
        end = pos
        while not data[end:end + 1].isspace():
            end += 1
        fields.append(data[pos:end])
        pos = end
    pos += 1                                   # the single whitespace after maxval
    magic, width, height, maxval = fields[0], int(fields[1]), int(fields[2]), int(fields[3])
    if magic != b"P6" or maxval != 255:
        raise ValueError("not an 8-bit binary PPM: %r maxval %d" % (magic, maxval))
    pixels = np.frombuffer(data, dtype=np.uint8, count=width * height * 3, offset=pos)
    return pixels.reshape(height, width, 3)


def screenshot(display, timeout_s=30.0):
    """The whole screen of ``display`` (e.g. ``":3"``) as an ``(H, W, 3)`` uint8 array.

    :raise RuntimeError: if ``xwd`` or ``convert`` fails.
    """
    env = dict(os.environ, DISPLAY=display)
    # -screen: one GetImage on the root window. Without it xwd reads every subwindow of another
    # visual (rviz's GL window) itself, which fails with BadDrawable while one is being mapped.
    xwd = subprocess.run(["xwd", "-root", "-screen", "-silent"], env=env, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, timeout=timeout_s)
    if xwd.returncode != 0 or not xwd.stdout:
        raise RuntimeError("xwd -root on %s failed: %s"
                           % (display, xwd.stderr.decode(errors="replace")))
    ppm = subprocess.run(["convert", "xwd:-", "ppm:-"], input=xwd.stdout, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, timeout=timeout_s)
    if ppm.returncode != 0:
        raise RuntimeError("convert xwd -> ppm failed: %s" % ppm.stderr.decode(errors="replace"))
    return decode_ppm(ppm.stdout).copy()


def save_png(image, path, timeout_s=30.0):
    """Write an ``(H, W, 3)`` uint8 array as PNG (via ImageMagick). Returns ``path``."""
    image = np.ascontiguousarray(image, dtype=np.uint8)
    header = b"P6\n%d %d\n255\n" % (image.shape[1], image.shape[0])
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    subprocess.run(["convert", "ppm:-", "png:" + path], input=header + image.tobytes(),
                   check=True, timeout=timeout_s, stderr=subprocess.PIPE)
    return path


# --- processes -----------------------------------------------------------------------------------

def _stop_group(proc, timeout_s=10.0):
    """SIGTERM, then SIGKILL, to the process group we started ``proc`` in; reaps it."""
    if proc is None or proc.poll() is not None:
        return
    for sig in (signal.SIGTERM, signal.SIGKILL):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            return
        try:
            proc.wait(timeout=timeout_s)
            return
        except subprocess.TimeoutExpired:
            continue
    proc.wait()


class VirtualScreen:
    """An ``Xvfb`` server on the first free display (chosen by Xvfb itself via ``-displayfd``).

    Use as a context manager or call :meth:`close`; the server is killed in every case.

    :param width, height: screen size [px], 24 bit depth.
    """

    def __init__(self, width=1280, height=800, timeout_s=30.0):
        read_fd, write_fd = os.pipe()
        self.proc = None
        self.display = None
        try:
            self.proc = subprocess.Popen(
                ["Xvfb", "-displayfd", str(write_fd), "-screen", "0", "%dx%dx24" % (width, height),
                 "-nolisten", "tcp", "-noreset"],
                pass_fds=(write_fd,), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                start_new_session=True)
            os.close(write_fd)
            write_fd = None
            number = b""
            deadline = time.monotonic() + timeout_s
            while not number.endswith(b"\n"):
                remaining = deadline - time.monotonic()
                if remaining <= 0 or self.proc.poll() is not None:
                    raise RuntimeError("Xvfb did not report a display within %.0f s (exit code %s)"
                                       % (timeout_s, self.proc.poll()))
                ready, _, _ = select.select([read_fd], [], [], min(remaining, 0.5))
                if ready:
                    chunk = os.read(read_fd, 64)
                    if not chunk:
                        raise RuntimeError("Xvfb closed -displayfd without a display number")
                    number += chunk
            self.display = ":" + number.decode().strip()
        except BaseException:
            self.close()
            raise
        finally:
            if write_fd is not None:
                os.close(write_fd)
            os.close(read_fd)

    def close(self):
        _stop_group(self.proc)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class RvizProcess:
    """``rviz -d CONFIG`` on ``display`` with software GL; stdout and stderr go to ``log_path``.

    rviz gets its own ``HOME`` (a temporary directory) so that it neither reads nor writes the
    user's ``~/.rviz``; ``ROS_MASTER_URI``, ``ROS_LOG_DIR`` etc. are inherited.
    """

    def __init__(self, config, display, log_path):
        self.config = os.path.abspath(config)
        self.log_path = log_path
        self._home = tempfile.mkdtemp(prefix="rviz_home_")
        runtime = os.path.join(self._home, "runtime")
        os.mkdir(runtime, 0o700)
        env = dict(os.environ, DISPLAY=display, LIBGL_ALWAYS_SOFTWARE="1", HOME=self._home,
                   XDG_RUNTIME_DIR=runtime)
        env.setdefault("ROS_HOME", os.path.join(os.path.expanduser("~"), ".ros"))
        os.makedirs(os.path.dirname(os.path.abspath(log_path)), exist_ok=True)
        self._log = open(log_path, "wb")
        self.proc = subprocess.Popen(["rviz", "-d", self.config], env=env, stdout=self._log,
                                     stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                     start_new_session=True)

    def alive(self):
        return self.proc.poll() is None

    def output(self):
        """Everything rviz has printed so far."""
        self._log.flush()
        with open(self.log_path, "rb") as f:
            return f.read().decode(errors="replace")

    def close(self):
        _stop_group(self.proc)
        self._log.close()
        shutil.rmtree(self._home, ignore_errors=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


#: Problems rviz reports on stdout that are known and harmless under software GL: the GLSL
#: program of the Map display's palette shader links with a sampler warning, the map renders.
KNOWN_HARMLESS = ("GLSL link result",)


def rviz_log_problems(output):
    """``[ERROR]``/``[FATAL]`` records (and plugin load failures) in rviz's output.

    rviz logs one record per ``[ INFO]``/``[ WARN]``/``[ERROR]``/``[FATAL]`` marker, possibly over
    several lines; records matching :data:`KNOWN_HARMLESS` are left out.
    """
    import re
    clean = re.sub(r"\x1b\[[0-9;]*m", "", output)
    records = re.split(r"(?=\[ ?(?:INFO|WARN|ERROR|FATAL|DEBUG)\])", clean)
    problems = []
    for record in records:
        record = record.strip()
        serious = record.startswith(("[ERROR]", "[FATAL]")) or "failed to load" in record
        if serious and not any(k in record for k in KNOWN_HARMLESS):
            problems.append(record)
    return problems
