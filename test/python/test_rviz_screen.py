"""The rviz screenshot helpers (v2x_perception.testing.rviz_screen) without rviz or a master.

Colour classes on the measured costmap palette, as shown at the shipped configs' alpha 0.7 over
their grey background and on colours that must not match; PPM decoding; the log filter; and,
where Xvfb, xwd and convert are installed, a real virtual screen that is killed on close.
"""
import shutil
import subprocess

import numpy as np
import pytest

from v2x_perception.testing import rviz_screen
from v2x_perception.testing.rviz_screen import (BAND_CLASS, CLASS_NAMES, MEASURED_RGB,
                                                class_counts, classify, decode_ppm,
                                                rviz_log_problems)


def label_of(rgb, background=None):
    return CLASS_NAMES[int(classify(np.array([[rgb]], dtype=np.uint8), background)[0, 0])]


def blend(rgb, alpha, grey):
    return tuple(int(round(alpha * c + (1.0 - alpha) * grey)) for c in rgb)


@pytest.mark.parametrize("value", [20, 40, 70, 100, -1])
def test_measured_palette_is_its_band_class(value):
    assert label_of(MEASURED_RGB[value]) == BAND_CLASS[value]


@pytest.mark.parametrize("value", [20, 40, 70, 100, -1])
@pytest.mark.parametrize("alpha", [0.5, 0.7, 1.0])
def test_blended_over_the_rviz_background_keeps_its_class(value, alpha):
    assert label_of(blend(MEASURED_RGB[value], alpha, 48)) == BAND_CLASS[value]


@pytest.mark.parametrize("rgb", [
    (48, 48, 48),      # rviz background
    (160, 160, 164),   # rviz Grid display lines
    (239, 239, 239),   # Qt panel
    (0, 0, 0), (255, 255, 255),
    (48, 140, 198),    # Qt highlight blue: not the palette's blue (hue 203 deg)
    (0, 255, 255),     # costmap 99 (cyan)
    (0, 255, 0),       # costmap illegal positive values
    (255, 128, 0),     # costmap illegal negative values
    (0, 96, 0),        # the colour test's background
])
def test_other_colours_are_no_band(rgb):
    assert label_of(rgb) == "other"


def test_neighbouring_bands_are_told_apart():
    # The hue steps between the bands are 25, 20 and 33 deg: no window may swallow a neighbour.
    labels = [label_of(MEASURED_RGB[v]) for v in (20, 40, 100, 70)]
    assert labels == ["blue", "purple", "pink", "red"]


def test_background_is_matched_with_a_tolerance():
    assert label_of((2, 94, 3), background=(0, 96, 0)) == "background"
    assert label_of((20, 96, 0), background=(0, 96, 0)) == "other"


def test_class_counts():
    image = np.array([[MEASURED_RGB[20], MEASURED_RGB[20], MEASURED_RGB[-1], (0, 0, 0)]],
                     dtype=np.uint8)
    counts = class_counts(classify(image))
    assert counts["blue"] == 2 and counts["teal-grey"] == 1 and counts["other"] == 1
    assert sum(counts.values()) == 4


def test_decode_ppm_with_comment():
    pixels = bytes([1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12])
    image = decode_ppm(b"P6\n# made by hand\n2 2\n255\n" + pixels)
    assert image.shape == (2, 2, 3)
    assert image[1, 0].tolist() == [7, 8, 9]
    with pytest.raises(ValueError):
        decode_ppm(b"P5\n2 2\n255\n" + pixels[:4])


def test_log_filter_keeps_errors_but_not_the_glsl_warning():
    glsl = ("\x1b[31m[ERROR] [1.0]: rviz/glsl120/indexed_8bit_image.vert\n"
            "rviz/glsl120/indexed_8bit_image.frag\n GLSL link result : \n"
            "active samplers with a different type refer to the same texture image unit\x1b[0m\n")
    plugin = ("[ERROR] [2.0]: PluginlibFactory: The plugin for class 'rviz/Mapp' failed to load."
              "  Error: ...\n")
    info = ("\x1b[0m[ INFO] [0.5]: rviz version 1.14.19\x1b[0m\n"
            "[rospack] Error: no such package media_export\n")
    assert rviz_log_problems(info + glsl) == []
    problems = rviz_log_problems(info + glsl + plugin)
    assert len(problems) == 1 and "rviz/Mapp" in problems[0]


def test_missing_tools_reads_path(monkeypatch, tmp_path):
    monkeypatch.setenv("PATH", str(tmp_path))
    assert rviz_screen.missing_tools() == list(rviz_screen.REQUIRED_TOOLS)


@pytest.mark.skipif(any(shutil.which(t) is None for t in ("Xvfb", "xwd", "convert")),
                    reason="Xvfb, xwd or convert not installed (Debian: xvfb x11-apps imagemagick)")
def test_virtual_screen_screenshot_and_cleanup(tmp_path):
    with rviz_screen.VirtualScreen(320, 200) as screen:
        assert screen.display.startswith(":")
        image = rviz_screen.screenshot(screen.display)
        assert image.shape == (200, 320, 3)
        png = rviz_screen.save_png(image, str(tmp_path / "shot.png"))
        identify = subprocess.run(["convert", png, "-format", "%w %h", "info:"],
                                  stdout=subprocess.PIPE, check=True)
        assert identify.stdout.split() == [b"320", b"200"]
        proc = screen.proc
    assert proc.poll() is not None, "Xvfb still running after close"
