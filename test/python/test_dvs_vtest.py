"""The paper's DVS observation on real footage (OpenCV's vtest.avi): walking people fire far more
events per pixel than people standing still and the rest of the scene. Ground truth: the
hand-checked boxes of test/data/vtest_people.yaml (not derived from the event model).
The report script runs once (about 20-60 s); the tests read its JSON and PNG."""
import json
import os
import subprocess
import sys

import cv2
import pytest

from v2x_perception.dvs.report import VTEST_AVI

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
ANNOTATIONS = os.path.join(REPO, "test", "data", "vtest_people.yaml")
REPORT = os.path.join(REPO, "scripts", "dvs_report")
needs_vtest = pytest.mark.skipif(not os.path.exists(VTEST_AVI),
                                 reason="%s missing (Debian package opencv-doc)" % VTEST_AVI)


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    prefix = str(tmp_path_factory.mktemp("dvs") / "dvs_vtest")
    out = subprocess.run([sys.executable, REPORT, prefix, "--annotations", ANNOTATIONS],
                         capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr
    with open(prefix + ".json") as f:
        data = json.load(f)
    return data, cv2.imread(prefix + ".png"), out.stdout


@needs_vtest
def test_moving_people_fire_far_more_events_than_still_people_and_background(report):
    result, _, stdout = report
    d = result["density_events_per_px_s"]
    # measured: moving 22, still 4.6, rest of frame 1.0 events / (px s) at threshold 0.3
    assert d["moving_people"] > 3.0 * d["still_people"]
    assert d["moving_people"] > 10.0 * d["rest_of_frame"]
    per = {p["name"]: p["density_events_per_px_s"] for p in result["persons"]}
    still = [per[p["name"]] for p in result["persons"] if p["state"] == "still"]
    moving = [per[p["name"]] for p in result["persons"] if p["state"] == "moving"]
    assert len(still) >= 2 and len(moving) >= 4
    assert min(moving) > 1.5 * max(still)      # every walker above every standing person
    assert result["event_model"]["positive_threshold"] == 0.3 and "moving/still" in stdout


@needs_vtest
def test_figure_shows_the_frame_next_to_its_events(report):
    _, figure, _ = report
    assert figure is not None and figure.shape == (576, 2 * 768, 3)
    right = figure[:, 768:]
    # ON (blue) and OFF (red) events both present, most of the event image dark
    assert (right[:, :, 0] > 128).mean() > 0.001 and (right[:, :, 2] > 128).mean() > 0.001
    assert (right.max(axis=2) < 60).mean() > 0.8


def test_dvs_report_says_when_the_video_is_missing(tmp_path):
    out = subprocess.run([sys.executable, REPORT, str(tmp_path / "x"), "--video",
                          str(tmp_path / "none.avi")], capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and "not found" in out.stderr
