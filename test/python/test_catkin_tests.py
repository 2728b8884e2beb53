"""`catkin_make run_tests` runs what `make test` runs: every gtest source, every rostest file and
the pytest suite are registered with catkin in the configured workspace (build/ws)."""
import glob
import os
import subprocess

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BUILD = os.path.join(REPO, "build", "ws", "build")


def _targets():
    if not os.path.isfile(os.path.join(BUILD, "Makefile")):
        pytest.skip("no configured workspace at %s (tools/build makes it)" % BUILD)
    out = subprocess.run(["make", "-C", BUILD, "help"], check=True, capture_output=True, text=True).stdout
    prefix = "_run_tests_v2x_perception_"
    return {line.split()[-1][len(prefix):] for line in out.splitlines() if line.split() and
            line.split()[-1].startswith(prefix)}


def test_every_test_is_registered_with_catkin():
    targets = _targets()
    gtests = {os.path.splitext(os.path.basename(p))[0]
              for p in glob.glob(os.path.join(REPO, "test", "*", "test_*.cpp"))}
    rostests = {os.path.basename(p) for p in glob.glob(os.path.join(REPO, "test", "rostest", "*.test"))}
    assert gtests and rostests
    assert {t[len("gtest_"):] for t in targets if t.startswith("gtest_test_")} == gtests
    assert {t[len("rostest_test_rostest_"):] for t in targets if t.startswith("rostest_test_rostest_")} == rostests
    assert "pytest_test_python" in targets
