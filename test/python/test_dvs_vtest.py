"""The paper's DVS observation on real footage (OpenCV's vtest.avi): walking people fire far more
events per pixel than people standing still and the rest of the scene. Ground truth: the
hand-checked boxes of test/data/vtest_people.yaml (not derived from the event model)."""
import json
import os
import subprocess
import sys

import pytest

from v2x_perception.dvs.event_model import EventCameraOptions
from v2x_perception.dvs.report import VTEST_AVI, load_annotations, measure

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
ANNOTATIONS = os.path.join(REPO, "test", "data", "vtest_people.yaml")
needs_vtest = pytest.mark.skipif(not os.path.exists(VTEST_AVI),
                                 reason="%s missing (Debian package opencv-doc)" % VTEST_AVI)


@pytest.fixture(scope="module")
def report():
    result, figure = measure(VTEST_AVI, load_annotations(ANNOTATIONS), EventCameraOptions())
    return result, figure


@needs_vtest
def test_moving_people_fire_far_more_events_than_still_people_and_background(report):
    result, _ = report
    d = result["density_events_per_px_s"]
    # measured: moving 22, still 4.6, rest of frame 1.0 events / (px s) at threshold 0.3
    assert d["moving_people"] > 3.0 * d["still_people"]
    assert d["moving_people"] > 10.0 * d["rest_of_frame"]
    per = {p["name"]: p["density_events_per_px_s"] for p in result["persons"]}
    still = [per[p["name"]] for p in result["persons"] if p["state"] == "still"]
    moving = [per[p["name"]] for p in result["persons"] if p["state"] == "moving"]
    assert len(still) >= 2 and len(moving) >= 4
    assert min(moving) > 1.5 * max(still)      # every walker above every standing person


@needs_vtest
def test_figure_shows_the_frame_next_to_its_events(report):
    _, figure = report
    assert figure.shape == (576, 2 * 768, 3)
    right = figure[:, 768:]
    assert (right[:, :, 0] > 128).mean() > 0.001 and (right[:, :, 2] > 128).mean() > 0.001


@needs_vtest
def test_dvs_report_script_writes_png_and_json(tmp_path):
    prefix = str(tmp_path / "dvs_vtest")
    out = subprocess.run([sys.executable, os.path.join(REPO, "scripts", "dvs_report"), prefix,
                          "--annotations", ANNOTATIONS], capture_output=True, text=True,
                         timeout=600)
    assert out.returncode == 0, out.stderr
    assert os.path.getsize(prefix + ".png") > 10000
    with open(prefix + ".json") as f:
        data = json.load(f)
    assert data["moving_to_still_ratio"] > 3.0 and "moving/still" in out.stdout


def test_dvs_report_says_when_the_video_is_missing(tmp_path):
    out = subprocess.run([sys.executable, os.path.join(REPO, "scripts", "dvs_report"),
                          str(tmp_path / "x"), "--video", str(tmp_path / "none.avi")],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and "not found" in out.stderr
