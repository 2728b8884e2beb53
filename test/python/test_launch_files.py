"""Every launch file in launch/ loads with roslaunch's own loader and resolves, in its default
case and with each boolean switch (default false) on, and pioneer3dx.launch also with its
default-true switch (prediction) off and its switches combined; optional drivers that are not
installed may only be missing when their switch is on. pioneer3dx.launch assembles the pipeline
its switches say (nodes, topics, parameters). Plus the checker itself on small launch files."""
import glob
import os

import pytest

from v2x_perception.launch_check import (LOAD_ERROR, MISSING_EXECUTABLE, MISSING_FILE,
                                         MISSING_PACKAGE, NODELET_TYPE, LaunchCase, check_launch,
                                         launch_cases, load_config, top_level_args)

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
LAUNCH_FILES = sorted(glob.glob(os.path.join(REPO, "launch", "*.launch")))
CASES = [c for path in LAUNCH_FILES for c in launch_cases(path)]
PIONEER = os.path.join(REPO, "launch", "pioneer3dx.launch")
# launch_cases turns each default-false switch on alone; these add the default-true switch off
# (prediction) and the switches that act together (gmapping, v2x, rviz with and without the
# prediction; the OBU's camera with v2x).
PIONEER_COMBINED = [LaunchCase(PIONEER, args) for args in (
    {"prediction": "false"},
    {"prediction": "false", "rviz": "true"},
    {"prediction": "false", "gmapping": "true"},
    {"prediction": "false", "v2x": "true"},
    {"gmapping": "true", "rviz": "true"},
    {"gmapping": "true", "v2x": "true", "obu_camera": "true", "rviz": "true", "grid_frame": "map"},
)]


def test_launch_files_are_found():
    names = {os.path.basename(p) for p in LAUNCH_FILES}
    assert {"pioneer3dx.launch", "static_mapping.launch", "sil.launch",
            "dynamic_grid.launch"} <= names


@pytest.mark.parametrize("case", CASES + PIONEER_COMBINED, ids=[c.label for c in CASES + PIONEER_COMBINED])
def test_launch_case_resolves(case):
    errors = check_launch(case.path, case.args)
    if not any(v == "true" for v in case.args.values()):
        assert errors == [], "\n".join(map(str, errors))
        return
    # A switch is on: only packages that are not installed on this machine may be missing
    # (drivers, Gmapping, depth_image_proc are not in Debian); anything else is a real error.
    real = [e for e in errors if e.kind != MISSING_PACKAGE]
    assert real == [], "\n".join(map(str, real))


def test_switches_of_the_new_launch_files():
    switches = {os.path.basename(c.path): set() for c in CASES}
    for c in CASES:
        switches[os.path.basename(c.path)].update(k for k, v in c.args.items() if v == "true")
    assert switches["pioneer3dx.launch"] == {"rosaria", "p2os", "sick_scan", "lms1xx",
                                             "gmapping", "rviz", "v2x", "obu_camera", "move_base"}
    assert switches["static_mapping.launch"] == {"depth_to_points", "rviz"}
    assert switches["sil.launch"] == {"rviz"}


def test_every_pioneer3dx_switch_is_covered():
    """Every boolean arg of pioneer3dx.launch is flipped from its default in some checked case."""
    booleans = {n: d for n, d, _ in top_level_args(PIONEER) if d in ("true", "false")}
    assert booleans == {"rosaria": "false", "p2os": "false", "sick_scan": "false",
                        "lms1xx": "false", "gmapping": "false", "rviz": "false",
                        "prediction": "true", "v2x": "false", "obu_camera": "false",
                        "move_base": "false"}
    flipped = {k for c in CASES + PIONEER_COMBINED if c.path == PIONEER
               for k, v in c.args.items() if k in booleans and v != booleans[k]}
    assert flipped == set(booleans)


def _pioneer(**args):
    """(nodes by name, params) of pioneer3dx.launch with ``args``."""
    config = load_config(PIONEER, {k: str(v) for k, v in args.items()})
    return {n.name: n for n in config.nodes}, {k: p.value for k, p in config.params.items()}


PIPELINE = {"v2x_manager", "robot_state_publisher", "dynamic_grid"}
PREDICTION = "load v2x_perception/OccupancyPredictionNodelet v2x_manager"
CONVERSION = "load v2x_perception/BinaryGridConversionNodelet v2x_manager"
V2X = {"geo_nav_transform", "global_frame", "ars408_radar", "obu", "obu_link"}


def test_pioneer3dx_default_laser_grid_prediction():
    nodes, params = _pioneer()
    assert set(nodes) == PIPELINE | {"occupancy_prediction"}
    assert nodes["occupancy_prediction"].args == PREDICTION
    assert nodes["dynamic_grid"].args == "load v2x_perception/DynamicGridNodelet v2x_manager"
    # On the dynamic grid's outputs (same namespace: dynamic_grid, and its static_grid as static layer).
    assert nodes["occupancy_prediction"].namespace == nodes["dynamic_grid"].namespace == "/"
    assert nodes["occupancy_prediction"].remap_args == []
    assert params["/occupancy_prediction/static_grid_topic"] == "static_grid"
    assert params["/occupancy_prediction/use_v2x"] is False
    assert params["/dynamic_grid/grid_frame"] == "odom"
    # Grids for a remote rviz: full every 5 s, _updates between (the prediction reads both).
    assert params["/dynamic_grid/full_grid_period_s"] == params["/occupancy_prediction/full_grid_period_s"] == 5.0


def test_pioneer3dx_without_prediction():
    nodes, params = _pioneer(prediction="false")
    assert set(nodes) == PIPELINE
    assert not any(k.startswith("/occupancy_prediction/") for k in params)
    nodes, _ = _pioneer(prediction="false", rviz="true")
    assert nodes["rviz"].args.split()[-1].endswith("/rviz/occupancy.rviz")


def test_pioneer3dx_gmapping_map_is_the_static_layer():
    nodes, params = _pioneer(gmapping="true", grid_frame="map")
    assert set(nodes) == PIPELINE | {"occupancy_prediction", "slam_gmapping", "binary_grid_conversion"}
    assert nodes["binary_grid_conversion"].args == CONVERSION
    # Gmapping publishes map; the conversion reads it and publishes prob_map; the prediction takes that.
    assert nodes["binary_grid_conversion"].remap_args == [["map", "map"]]
    assert nodes["slam_gmapping"].namespace == nodes["binary_grid_conversion"].namespace == "/"
    assert params["/occupancy_prediction/static_grid_topic"] == "prob_map"
    assert params["/binary_grid_conversion/encoding"] == "ternary"
    assert params["/dynamic_grid/grid_frame"] == "map"


def test_pioneer3dx_v2x_obu_and_rsu_link():
    nodes, params = _pioneer(v2x="true", station_id=7, global_datum_lat=50.78, global_datum_lon=6.06,
                             v2x_keys="/keys", rsu_address="192.168.0.10", rsu_port=47001)
    assert set(nodes) == PIPELINE | {"occupancy_prediction"} | V2X
    assert params["/occupancy_prediction/use_v2x"] is True
    assert params["/obu/station_id"] == params["/obu_link/station_id"] == 7
    assert (params["/global_frame/global_datum_lat_deg"], params["/global_frame/global_datum_lon_deg"]) == (50.78, 6.06)
    assert params["/obu_link/private_key"] == "/keys/station_7.key.pem"
    assert params["/obu_link/trust_store"] == "/keys"
    assert (params["/obu_link/rsu_address"], params["/obu_link/rsu_port"]) == ("192.168.0.10", 47001)
    assert params["/obu_link/rsu_station_id"] == 1000
    # Defaults: unsigned without keys, no camera; an explicit key path wins over v2x_keys.
    nodes, params = _pioneer(v2x="true", obu_camera="true", v2x_keys="/keys", private_key="/other.pem")
    assert set(nodes) == PIPELINE | {"occupancy_prediction", "camera_detector"} | V2X
    assert params["/obu_link/private_key"] == "/other.pem"
    _, params = _pioneer(v2x="true")
    assert params["/obu_link/private_key"] == params["/obu_link/trust_store"] == ""
    assert params["/obu_link/station_id"] == 1


def test_pioneer3dx_frames_follow_rep105():
    """One parent per frame: the URDF holds the mounts, the GPS chain ends in odom (or Gmapping's map)."""
    nodes, params = _pioneer()
    assert nodes["robot_state_publisher"].package == "robot_state_publisher"
    assert '<joint name="laser_mount"' in params["/robot_description"]
    for gmapping, global_frame, attach in (("false", "map", "odom"), ("true", "v2x_map", "map")):
        _, params = _pioneer(v2x="true", gmapping=gmapping, grid_frame="map" if gmapping == "true" else "odom")
        assert params["/global_frame/global_frame"] == params["/obu/global_frame"] == global_frame
        assert params["/global_frame/base_parent_frame"] == attach
        assert params["/ars408_radar/publish_mount_tf"] is False  # the URDF's radar_mount instead
        if gmapping == "true":
            assert params["/slam_gmapping/map_frame"] == attach


def test_pioneer3dx_move_base_consumes_the_bands_and_the_prediction():
    """costmap_2d's StaticLayers must keep bands 20-70 (not trinary) and take predicted_grid too."""
    nodes, params = _pioneer(move_base="true", gmapping="true", grid_frame="map")
    assert nodes["move_base"].package == "move_base"
    for costmap, frame in (("global_costmap", "map"), ("local_costmap", "odom")):
        p = {k[len("/move_base/%s/" % costmap):]: v for k, v in params.items()
             if k.startswith("/move_base/%s/" % costmap)}
        assert p["global_frame"] == frame
        layers = {layer["name"]: layer["type"] for layer in p["plugins"]}
        assert layers["occupancy"] == "costmap_2d::StaticLayer"
        assert p["occupancy/map_topic"] == "prob_grid"
        assert p["occupancy/trinary_costmap"] is False and p["occupancy/lethal_cost_threshold"] == 100
        assert p["occupancy/subscribe_to_updates"] is True
    local = {layer["name"] for layer in params["/move_base/local_costmap/plugins"]}
    assert "prediction" in local
    assert params["/move_base/local_costmap/prediction/map_topic"] == "predicted_grid"
    assert params["/move_base/local_costmap/prediction/use_maximum"] is True


def test_pioneer3dx_rviz_opens_the_prediction_config():
    nodes, _ = _pioneer(rviz="true", grid_frame="map")
    words = nodes["rviz"].args.split()
    assert words[words.index("-d") + 1].endswith("/rviz/prediction.rviz")
    assert words[words.index("-f") + 1] == "map"
    assert set(nodes) == PIPELINE | {"occupancy_prediction", "rviz"}   # one rviz only


def write(tmp_path, body, name="t.launch"):
    path = tmp_path / name
    path.write_text("<launch>\n%s\n</launch>\n" % body)
    return str(path)


def kinds(errors):
    return [e.kind for e in errors]


def test_missing_driver_counts_only_when_its_switch_is_on(tmp_path):
    path = write(tmp_path, '<arg name="drv" default="false"/>\n'
                 '<node if="$(arg drv)" pkg="no_such_pkg_v2x" type="drv_node" name="drv"/>\n'
                 '<node if="$(arg drv)" pkg="nodelet" type="nodelet" name="n" '
                 'args="load no_such_pkg_v2x/X mgr"/>')
    assert check_launch(path, {}) == []
    errors = check_launch(path, {"drv": "true"})
    assert kinds(errors) == [MISSING_PACKAGE, MISSING_PACKAGE]
    assert all(e.package == "no_such_pkg_v2x" for e in errors)
    assert [c.args for c in launch_cases(path)] == [{}, {"drv": "true"}]


def test_unknown_nodelet_type_and_executable_are_errors(tmp_path):
    path = write(tmp_path,
                 '<node pkg="nodelet" type="nodelet" name="a" '
                 'args="load v2x_perception/NoSuchNodelet mgr"/>\n'
                 '<node pkg="nodelet" type="nodelet" name="b" '
                 'args="load v2x_perception/DynamicGridNodelet mgr"/>\n'
                 '<node pkg="v2x_perception" type="no_such_script" name="c"/>')
    errors = check_launch(path, {})
    assert kinds(errors) == [NODELET_TYPE, MISSING_EXECUTABLE]
    assert "v2x_perception/NoSuchNodelet is not exported" in errors[0].message
    assert "DynamicGridNodelet" in errors[0].message       # lists what is exported


def test_missing_rosparam_file_include_and_rviz_config_are_errors(tmp_path):
    yaml_missing = write(tmp_path, '<node pkg="v2x_perception" type="dvs_event_node" name="d">'
                         '<rosparam command="load" file="%s/none.yaml"/></node>' % tmp_path, "a.launch")
    assert kinds(check_launch(yaml_missing, {})) == [LOAD_ERROR]
    include_missing = write(tmp_path, '<include file="%s/none.launch"/>' % tmp_path, "b.launch")
    assert kinds(check_launch(include_missing, {})) == [LOAD_ERROR]
    find_missing = write(tmp_path, '<param name="p" value="$(find no_such_pkg_v2x)/x"/>', "c.launch")
    assert kinds(check_launch(find_missing, {})) in ([MISSING_PACKAGE], [LOAD_ERROR])
    rviz_missing = write(tmp_path, '<node pkg="rviz" type="rviz" name="r" args="-d %s/none.rviz"/>'
                         % tmp_path, "d.launch")
    assert kinds(check_launch(rviz_missing, {})) == [MISSING_FILE]


def test_required_args_get_a_placeholder(tmp_path):
    path = write(tmp_path, '<arg name="station_id"/>\n<param name="sid" value="$(arg station_id)"/>')
    (case,) = launch_cases(path)
    assert check_launch(case.path, case.args) == []
    assert kinds(check_launch(path, {})) == [LOAD_ERROR]      # really required


def test_demo_launch_trust_stores_hold_public_keys_only():
    """No node of v2x_demo.launch gets the key directory (every station's private key) as its
    trust store: the keygen's public-key YAML instead (issue 18)."""
    from v2x_perception.launch_check import load_config
    config = load_config(os.path.join(REPO, "launch", "v2x_demo.launch"), {"keys": "/tmp/k"})
    stores = {k: v for k, v in config.params.items() if k.endswith("/trust_store")}
    assert len(stores) == 4, stores
    assert all(p.value == "/tmp/k/trust.yaml" for p in stores.values()), stores


def test_obu_link_code_default_rsu_station_id_matches_its_config():
    import yaml
    from v2x_perception.link.obu_link_node import DEFAULT_RSU_STATION_ID
    with open(os.path.join(REPO, "config", "obu_link.yaml")) as f:
        assert yaml.safe_load(f)["rsu_station_id"] == DEFAULT_RSU_STATION_ID == 1000
