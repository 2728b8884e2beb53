"""Scenario YAML validation and motion models (v2x_perception.sim.scenario)."""

import copy
import math

import numpy as np
import pytest
import yaml

from v2x_perception.sim.scenario import (ConstantVelocityMotion, PathMotion, ScenarioError,
                                         load_scenario, parse_scenario, shipped_scenarios)

MINIMAL = {
    "name": "t",
    "duration_s": 5.0,
    "pedestrians": [
        {"id": 1, "shape": {"type": "circle", "radius_m": 0.25},
         "motion": {"type": "constant_velocity", "start": [5.0, 0.0], "velocity_mps": [0.0, 1.0]}},
    ],
}


def with_change(path, value):
    """MINIMAL with the value at ``path`` (list of keys/indices) replaced; None deletes."""
    data = copy.deepcopy(MINIMAL)
    node = data
    for key in path[:-1]:
        node = node[key]
    if value is None:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return data


# --- shipped scenarios ----------------------------------------------------------------------

def test_the_four_required_scenarios_are_shipped():
    required = {"single_pedestrian", "mixed", "occlusion", "vehicle_approach"}
    assert required <= set(shipped_scenarios())


@pytest.mark.parametrize("name", shipped_scenarios())
def test_every_shipped_scenario_loads(name):
    scenario = load_scenario(name)
    assert scenario.name == name
    assert scenario.duration_s > 0.0 and scenario.pedestrians


def test_single_pedestrian_walks_at_0_1_mps_in_plus_y():
    scenario = load_scenario("single_pedestrian")
    assert len(scenario.pedestrians) == 1
    s0, s10 = (scenario.pedestrian_states(t)[0] for t in (0.0, 10.0))
    np.testing.assert_allclose(s0.velocity, [0.0, 0.1])
    np.testing.assert_allclose(s10.position - s0.position, [0.0, 1.0], atol=1e-12)
    assert s0.moving
    # The ego waits.
    assert scenario.ego.pose(0.0) == scenario.ego.pose(30.0)


def test_mixed_has_standing_and_walking_pedestrians():
    states = load_scenario("mixed").pedestrian_states(3.0)
    moving = {s.group: s.moving for s in states if s.group in ("standing", "walking")}
    assert any(s.moving for s in states) and any(not s.moving for s in states)
    assert moving["standing"] is False


def test_vehicle_approach_ego_drives_then_stops():
    ego = load_scenario("vehicle_approach").ego
    p0, p4, p_end = ego.pose(0.0), ego.pose(4.0), ego.pose(16.0)
    assert p4.x_m - p0.x_m == pytest.approx(8.0)
    assert np.linalg.norm(ego.velocity(16.0)) == 0.0 and p_end.x_m == pytest.approx(2.5)


# --- validation errors ----------------------------------------------------------------------

@pytest.mark.parametrize("path,value,expected", [
    (["colour"], "red", r"t\.yaml: colour: unknown key"),
    (["pedestrians", 0, "shape", "radius"], 0.3, r"pedestrians\[0\]\.shape\.radius: unknown key"),
    (["pedestrians", 0, "shape", "radius_m"], -0.2,
     r"pedestrians\[0\]\.shape\.radius_m: must be > 0, got -0\.2"),
    (["pedestrians", 0, "motion", "velocity_mps"], [0.0, 40.0],
     r"pedestrians\[0\]\.motion\.velocity_mps: speed 40 m/s exceeds"),
    (["pedestrians", 0, "motion", "velocity_mps"], [0.0, "fast"],
     r"pedestrians\[0\]\.motion\.velocity_mps: must be a list of 2 numbers"),
    (["pedestrians", 0, "motion", "start"], None,
     r"pedestrians\[0\]\.motion\.start: required key is missing"),
    (["duration_s"], None, r"t\.yaml: duration_s: required key is missing"),
    (["duration_s"], -1.0, r"duration_s: must be > 0"),
    (["pedestrians", 0, "motion", "type"], "teleport",
     r"pedestrians\[0\]\.motion\.type: must be one of standing, constant_velocity"),
    (["lidar"], {"rate_hz": 0.0}, r"lidar\.rate_hz: must be > 0"),
    (["lidar"], {"rate": 10.0}, r"lidar\.rate: unknown key \(allowed here: fov_deg"),
    (["seed"], 1.5, r"seed: must be an integer"),
])
def test_invalid_scenarios_name_file_and_key_path(path, value, expected):
    with pytest.raises(ScenarioError, match=expected):
        parse_scenario(with_change(path, value), "t.yaml")


def test_bad_waypoint_speed_and_stop_and_go_durations_are_rejected():
    base = {"id": 2, "shape": {"type": "circle", "radius_m": 0.2},
            "motion": {"type": "stop_and_go", "waypoints": [[0, 0], [1, 0]], "speed_mps": 1.0,
                       "walk_s": 1.0, "stop_s": 1.0}}
    for key, value, expected in (("speed_mps", 0.0, r"speed_mps: must be > 0"),
                                 ("speed_mps", 9.0, r"speed_mps: must be <= 6"),
                                 ("walk_s", -1.0, r"walk_s: must be > 0")):
        data = copy.deepcopy(MINIMAL)
        ped = copy.deepcopy(base)
        ped["motion"][key] = value
        data["pedestrians"].append(ped)
        with pytest.raises(ScenarioError, match=r"pedestrians\[1\]\.motion\." + expected):
            parse_scenario(data, "t.yaml")


def test_negative_ellipse_axis_and_duplicate_id_are_rejected():
    data = copy.deepcopy(MINIMAL)
    data["pedestrians"][0]["shape"] = {"type": "ellipse", "semi_axes_m": [0.2, -0.1]}
    with pytest.raises(ScenarioError, match=r"shape\.semi_axes_m\[1\]: must be > 0"):
        parse_scenario(data, "t.yaml")
    data = copy.deepcopy(MINIMAL)
    data["pedestrians"].append(copy.deepcopy(data["pedestrians"][0]))
    with pytest.raises(ScenarioError, match=r"pedestrians\[1\]\.id: duplicate"):
        parse_scenario(data, "t.yaml")


def test_file_errors_name_the_file(tmp_path):
    bad = tmp_path / "broken.yaml"
    bad.write_text(yaml.safe_dump(with_change(["pedestrians", 0, "shape", "radius_m"], 0.0)))
    with pytest.raises(ScenarioError, match=r"/broken\.yaml: pedestrians\[0\]\.shape\.radius_m"):
        load_scenario(str(bad))
    not_yaml = tmp_path / "nope.yaml"
    not_yaml.write_text("name: [unclosed\n")
    with pytest.raises(ScenarioError, match=r"nope\.yaml: <top level>: not valid YAML"):
        load_scenario(str(not_yaml))
    with pytest.raises(ScenarioError, match="no shipped scenario of that name"):
        load_scenario("no_such_scenario")


# --- motion models --------------------------------------------------------------------------

def test_constant_velocity_position_at_t_and_start_delay():
    m = ConstantVelocityMotion([1.0, 2.0], [0.5, -0.25], start_delay_s=2.0)
    s = m.state(1.0)
    np.testing.assert_allclose(s.position, [1.0, 2.0])
    assert not s.moving
    s = m.state(6.0)
    np.testing.assert_allclose(s.position, [3.0, 1.0])
    np.testing.assert_allclose(s.velocity, [0.5, -0.25])
    assert s.moving and s.heading_rad == pytest.approx(math.atan2(-0.25, 0.5))


def test_waypoints_follow_the_polyline_and_stop_at_the_end():
    m = PathMotion([[0.0, 0.0], [3.0, 0.0], [3.0, 4.0]], speed_mps=1.0)
    np.testing.assert_allclose(m.state(2.0).position, [2.0, 0.0])
    np.testing.assert_allclose(m.state(3.0).position, [3.0, 0.0])      # at the corner
    s = m.state(5.0)
    np.testing.assert_allclose(s.position, [3.0, 2.0])
    np.testing.assert_allclose(s.velocity, [0.0, 1.0])
    end = m.state(100.0)
    np.testing.assert_allclose(end.position, [3.0, 4.0])
    assert not end.moving and end.heading_rad == pytest.approx(math.pi / 2.0)


def test_stop_and_go_timing():
    m = PathMotion([[0.0, 0.0], [100.0, 0.0]], speed_mps=2.0, start_delay_s=1.0,
                   walk_s=3.0, stop_s=2.0)
    # t: 0-1 delay, 1-4 walk, 4-6 stop, 6-9 walk, 9-11 stop ...
    expectations = [(0.5, 0.0, False), (2.0, 2.0, True), (4.0, 6.0, False), (5.9, 6.0, False),
                    (6.0, 6.0, True), (7.5, 9.0, True), (10.0, 12.0, False)]
    for t, x, moving in expectations:
        s = m.state(t)
        assert s.position[0] == pytest.approx(x), t
        assert s.moving is moving, t


def test_ellipse_follows_heading_when_asked():
    data = copy.deepcopy(MINIMAL)
    data["pedestrians"][0]["shape"] = {"type": "ellipse", "semi_axes_m": [0.15, 0.25]}
    state = parse_scenario(data).pedestrian_states(1.0)[0]
    assert state.yaw_rad == pytest.approx(math.pi / 2.0)      # walking in +y
    data["pedestrians"][0]["shape"].update({"follow_heading": False, "yaw_deg": 30.0})
    assert parse_scenario(data).pedestrian_states(1.0)[0].yaw_rad == pytest.approx(math.radians(30))


def test_with_ego_pose_moves_only_the_ego():
    import math as _math
    from v2x_perception.sim.scenario import ScenarioError, load_scenario, with_ego_pose
    a = load_scenario("v2x_crossing")
    b = with_ego_pose(a, [12.0, 1.5, 180.0])
    pose = b.ego.pose(3.0)
    assert (pose.x_m, pose.y_m) == (12.0, 1.5) and abs(pose.yaw_rad - _math.pi) < 1e-12
    assert b.pedestrians == a.pedestrians and b.world == a.world and b.duration_s == a.duration_s
    for bad in ([1.0, 2.0], [1.0, float("nan"), 0.0], "x"):
        with pytest.raises(ScenarioError):
            with_ego_pose(a, bad)
