"""The paper's system end to end (issue 15): v2x_crossing on three ROS masters, link off and on.

Vehicles A and B each run the real DynamicGridNodelet and OccupancyPredictionNodelet on their
own simulated lidar of one scene, the OBU node and the signed UDP link; the RSU runs rsu_node. A
parked van hides the pedestrian from A for about 6 s while B sees it. Asserted, from the
recorders (v2x_perception.coop.report):

* the V2X gain t_lidar - t_v2x is at least the time the pedestrian is hidden from A minus 0.5 s;
* A's V2X-fed track lies within 0.5 m (p95) of the truth;
* once A sees the pedestrian itself, its tracks hold exactly one object for it (0 frames with two);
* the chain delivers: B's scans reach A's prediction, every sample within 1 s. The 300 ms p95
  latency goal is a performance figure: `v2x_cooperative_demo` (make demo) reports it, and the
  README gives its value; a test on a loaded machine does not time it.

Needs the built workspace (make build); about 45 s.
"""

import math
import os
import shutil
import tempfile

import pytest

from v2x_perception.testing.multimaster import DEVEL_SETUP

pytestmark = pytest.mark.skipif(
    not os.path.exists(DEVEL_SETUP) or not shutil.which('rosmaster', path='/usr/bin'),
    reason='needs the built workspace (make build) and rosmaster')


@pytest.fixture(scope='module')
def metrics():
    from v2x_perception.coop import report, scene
    out = tempfile.mkdtemp(prefix='v2x_coop_test_')
    try:
        runs = {mode: scene.run(mode, out, out, 0.0) for mode in ('lidar', 'v2x')}
        m = report.evaluate(runs)
        m['summary'] = report.summary(m)
        yield m
    finally:
        shutil.rmtree(out, ignore_errors=True)


def test_the_van_hides_the_pedestrian_from_a_while_b_sees_it(metrics):
    hits = metrics['first_lidar_hit_s']
    assert hits['B'] < 3.0 and hits['A'] > hits['B'] + 4.0, metrics['summary']
    # Without the link A holds the pedestrian only after its own lidar sees it.
    assert metrics['t_lidar_s'] >= hits['A'], metrics['summary']


def test_v2x_gain_covers_the_hidden_time(metrics):
    assert math.isfinite(metrics['t_v2x_s']), metrics['summary']
    assert metrics['goals']['v2x_gain'], metrics['summary']
    # It is B's perception that A holds: not before B could see the pedestrian.
    assert metrics['t_v2x_s'] >= metrics['first_lidar_hit_s']['B'], metrics['summary']


def test_v2x_fed_position_error(metrics):
    assert metrics['position_error_m']['n'] >= 20, metrics['summary']
    assert metrics['goals']['position_error_p95'], metrics['summary']


def test_one_track_for_the_pedestrian_once_a_sees_it(metrics):
    assert metrics['frames_after_a_sees_it'] >= 10, metrics['summary']
    assert metrics['duplicate_frames'] == 0, metrics['summary']


def test_the_chain_delivers_b_scans_to_a_prediction(metrics):
    lat = metrics['latency_s']
    assert lat['n'] >= 10, metrics['summary']
    assert 0.0 < lat['median'] and lat['max'] < 1.0, metrics['summary']
