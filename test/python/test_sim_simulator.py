"""Simulator stepping and top-view rendering (v2x_perception.sim.simulator, .topview)."""

import numpy as np
import pytest

from v2x_perception.sim.geometry import distance_to_boundaries
from v2x_perception.sim.lidar import scan_to_points
from v2x_perception.sim.scenario import load_scenario, with_overrides
from v2x_perception.sim.simulator import LaserMount, Simulator, pedestrian_primitives
from v2x_perception.sim import topview


def hit_labels(frame):
    return {frame.primitive_labels[i] for i in frame.hit_index if i >= 0}


def test_scan_count_and_times_cover_the_duration():
    sim = Simulator(with_overrides(load_scenario("single_pedestrian"), duration_s=2.0))
    assert sim.num_scans == 51                       # t = 0, 0.04, ..., 2.0
    assert sim.scan_time(50) == pytest.approx(2.0)


def test_measured_hits_lie_on_the_world_within_noise():
    scenario = load_scenario("mixed")
    sim = Simulator(scenario)
    lidar = scenario.lidar
    for frame in (sim.frame(0.0), sim.frame(4.0)):
        pts, beams = scan_to_points(frame.ranges_m, lidar.angle_min_rad, lidar.angle_increment_rad)
        pts_map = frame.laser_pose.apply(pts)
        circles, _, ellipses, _ = pedestrian_primitives(frame.pedestrians)
        d = distance_to_boundaries(pts_map, scenario.world.segment_array(),
                                   np.concatenate((scenario.world.pole_array(), circles)),
                                   ellipses)
        # Noise is along the beam, so 6 sigma bounds the distance to the surface.
        assert len(pts) > 400
        assert np.max(d) < 6.0 * lidar.range_noise_std_m


def test_pedestrian_is_seen_where_the_ground_truth_is():
    sim = Simulator(load_scenario("single_pedestrian"))
    frame = sim.frame(10.0)
    ped = frame.pedestrians[0]
    beams = [b for b, i in enumerate(frame.hit_index) if i >= 0
             and frame.primitive_labels[i] == "pedestrian:1"]
    assert len(beams) >= 5
    expected = np.hypot(ped.position[0] - frame.laser_pose.x_m,
                        ped.position[1] - frame.laser_pose.y_m) - ped.shape.radius_m
    assert np.min(frame.true_ranges_m[beams]) == pytest.approx(expected, abs=1e-3)


def test_occlusion_scenario_hides_the_far_pedestrian_behind_the_near_one():
    sim = Simulator(load_scenario("occlusion"))
    visible, hidden = sim.frame(3.5), sim.frame(5.0)
    assert {"pedestrian:1", "pedestrian:2"} <= hit_labels(visible)
    assert "pedestrian:1" in hit_labels(hidden) and "pedestrian:2" not in hit_labels(hidden)


def test_same_seed_gives_identical_scans_and_seed_override_changes_them():
    scenario = load_scenario("occlusion")
    a = [f.ranges_m for f in Simulator(scenario).frames()][:10]
    b = [f.ranges_m for f in Simulator(scenario).frames()][:10]
    c = [f.ranges_m for f in Simulator(scenario, seed=99).frames()][:10]
    np.testing.assert_array_equal(np.array(a), np.array(b))
    assert not np.array_equal(np.array(a), np.array(c))


def test_laser_pose_follows_the_driving_ego_and_the_mount():
    scenario = load_scenario("vehicle_approach")
    sim = Simulator(scenario, LaserMount(x_m=0.5, y_m=0.1))
    start, later = sim.frame(0.0).laser_pose, sim.frame(2.0).laser_pose
    assert (start.x_m, start.y_m) == pytest.approx((-13.5, -1.65))
    assert later.x_m - start.x_m == pytest.approx(4.0)


def test_topview_renders_a_png_from_the_scenario(tmp_path):
    scenario = with_overrides(load_scenario("occlusion"), duration_s=6.0)
    data = topview.data_from_simulation(scenario, scan_stride=10)
    assert set(data.tracks) == {1, 2} and data.num_scans == 151
    assert len(data.hit_points_m) > 1000
    out = topview.render(data, str(tmp_path / "occlusion.png"))
    with open(out, "rb") as png:
        header = png.read(8)
    assert header == b"\x89PNG\r\n\x1a\n"
    assert (tmp_path / "occlusion.png").stat().st_size > 20000
