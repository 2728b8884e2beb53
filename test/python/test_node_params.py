"""The rospy nodes' parameters: one dataclass per node (field name = parameter name, the default
in the field), filled once at start by ``node_runner.config_from_params`` and checked there.

* ``config_from_dict``: types (also as the strings ``from __future__ import annotations`` makes
  of them: this module has it), lists, maps, Optional, required fields, unknown keys listed,
  sections (maps without a field) left alone;
* every node's defaults, its section of config/*.yaml, and its private parameters in every
  launch file and rostest (default arguments) give a valid config with no unknown name;
* on a real ROS master: a bad value ends the node with one fatal line naming the parameter
  (exit code 1, no traceback), and the private reader warns about a typo but not a section.
"""
from __future__ import annotations

import dataclasses
import glob
import os
import shutil
import tempfile
import time
import typing
from typing import Dict, List, Optional, Tuple

import pytest
import yaml

from v2x_perception.carla_bridge.node import CarlaBridgeConfig
from v2x_perception.coop.recorder import SceneRecorderConfig
from v2x_perception.dvs.node import DvsEventNodeConfig
from v2x_perception.launch_check import launch_cases, load_config
from v2x_perception.link.obu_link_node import ObuLinkConfig
from v2x_perception.link.ros_link import LinkConfig
from v2x_perception.node_runner import _field_types, config_from_dict
from v2x_perception.obu.camera_node import CameraNodeConfig
from v2x_perception.obu.gps_nodes import GeoNavTransformConfig, GlobalFrameConfig
from v2x_perception.obu.obu_node import ObuNodeConfig
from v2x_perception.obu.radar_node import RadarNodeConfig
from v2x_perception.rsu.rsu_node import RsuNodeConfig
from v2x_perception.sim.node import ScenarioNodeConfig
from v2x_perception.soak_monitor import SoakMonitorConfig
from v2x_perception.testing.multimaster import DEVEL_SETUP, Harness
from v2x_perception.testing.synthetic_obu_node import SyntheticObuConfig
from v2x_perception.topic_bandwidth import TopicBandwidthConfig

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

#: Executable (scripts/) -> its config and the configs of the other names it reads there (LinkNode's).
NODE_CONFIGS = {
    "obu_node": (ObuNodeConfig, ()),
    "ars408_radar_node": (RadarNodeConfig, ()),
    "camera_detector_node": (CameraNodeConfig, ()),
    "geo_nav_transform_node": (GeoNavTransformConfig, ()),
    "global_frame_node": (GlobalFrameConfig, ()),
    "scenario_node": (ScenarioNodeConfig, ()),
    "dvs_event_node": (DvsEventNodeConfig, ()),
    "v2x_scene_recorder": (SceneRecorderConfig, ()),
    "synthetic_obu": (SyntheticObuConfig, ()),
    "carla_bridge": (CarlaBridgeConfig, ()),
    "topic_bandwidth": (TopicBandwidthConfig, ()),
    "soak_monitor": (SoakMonitorConfig, ()),
    "rsu_node": (RsuNodeConfig, (LinkConfig,)),
    "obu_link_node": (ObuLinkConfig, (LinkConfig,)),
}
#: What a node needs that has no default (set by every launch file that starts it).
REQUIRED = {
    GlobalFrameConfig: {"global_datum_lat_deg": 50.78, "global_datum_lon_deg": 6.06},
    SceneRecorderConfig: {"output_prefix": "/tmp/x", "end_time_s": 10.0},
    TopicBandwidthConfig: {"topics": ["scan"], "output": "/tmp/x.json"},
    SoakMonitorConfig: {"output": "/tmp/x.csv"},
    LinkConfig: {"station_id": 7},  # set per vehicle (launch args)
}


@dataclasses.dataclass
class Example:
    count: int = 1
    ratio: float = 0.5
    on: bool = False
    name: str = "a"
    xyz: List[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])
    polygon: List[Tuple[float, float]] = dataclasses.field(default_factory=list)
    seed: Optional[int] = None
    ids: Dict[str, int] = dataclasses.field(default_factory=dict)
    extra: dict = dataclasses.field(default_factory=dict)

    def __post_init__(self):
        if self.count < 0:
            raise ValueError("~count must be >= 0, got %r" % self.count)


@dataclasses.dataclass
class Needs:
    output: str
    period_s: float = 1.0


def test_values_are_converted_to_the_field_types():
    cfg, unknown = config_from_dict(Example, {
        "count": 3, "ratio": 2, "on": True, "name": "b", "xyz": [1, 2, 3.5],
        "polygon": [[0, 0], [1, 0.5]], "seed": 7, "ids": {"a": 1}, "extra": {"k": [1]}}, "/n")
    assert unknown == []
    assert cfg == Example(3, 2.0, True, "b", [1.0, 2.0, 3.5], [(0.0, 0.0), (1.0, 0.5)], 7,
                          {"a": 1}, {"k": [1]})
    assert isinstance(cfg.ratio, float) and all(isinstance(v, float) for v in cfg.xyz)
    assert config_from_dict(Example, {"seed": None}, "/n")[0].seed is None
    assert config_from_dict(Example, {}, "/n")[0] == Example()


@pytest.mark.parametrize("values, message", [
    ({"count": 1.5}, "/n/count must be int, got 1.5"),
    ({"count": True}, "/n/count must be int"),
    ({"ratio": "0.5"}, "/n/ratio must be float, got '0.5'"),
    ({"on": 1}, "/n/on must be bool, got 1"),
    ({"name": 3}, "/n/name must be str"),
    ({"xyz": 1.0}, "/n/xyz must be a list"),
    ({"xyz": [1.0, "y", 2.0]}, r"/n/xyz\[1\] must be float"),
    ({"polygon": [[0.0, 0.0, 1.0]]}, r"/n/polygon\[0\] must be a list of 2"),
    ({"seed": "x"}, "/n/seed must be int"),
    ({"ids": [1]}, "/n/ids must be a map"),
    ({"ids": {"a": "b"}}, "/n/ids/a must be int"),
    ({"count": -1}, "~count must be >= 0"),          # the dataclass's own check
])
def test_a_bad_value_names_its_parameter(values, message):
    with pytest.raises(ValueError, match=message):
        config_from_dict(Example, values, "/n/")


def test_unknown_keys_are_listed_but_sections_are_left_to_their_configs():
    cfg, unknown = config_from_dict(Example, {"cuont": 2, "name": "x", "fusion": {"a": 1},
                                              "signal": {}, "zz": [1]}, "/n")
    assert cfg.name == "x" and cfg.count == 1
    assert unknown == ["cuont", "zz"]


def test_required_fields_and_fixed_fields():
    with pytest.raises(ValueError, match="/n/output is required"):
        config_from_dict(Needs, {"period_s": 2.0}, "/n")
    assert config_from_dict(Needs, {"output": "f"}, "/n")[0] == Needs("f", 1.0)
    # A fixed field is the node's: not read (so not checked) from the parameters.
    assert config_from_dict(Needs, {"output": 5}, "/n", output="g")[0].output == "g"


@pytest.mark.parametrize("cls", sorted({c for c, _ in NODE_CONFIGS.values()} |
                                       {o for _, also in NODE_CONFIGS.values() for o in also},
                                       key=lambda c: c.__name__),
                         ids=lambda c: c.__name__)
def test_every_node_config_has_valid_defaults_and_refuses_a_wrong_type(cls):
    cfg, unknown = config_from_dict(cls, dict(REQUIRED.get(cls, {})), "/node")
    assert unknown == []
    # Every field's parameter is typed: a value of another kind (a map) is refused by name.
    for name, kind in _field_types(cls).items():
        if (typing.get_origin(kind) or kind) is dict:
            continue
        with pytest.raises(ValueError, match="(/node/|~)%s must" % name):
            config_from_dict(cls, dict(REQUIRED.get(cls, {}), **{name: {"a": 1}}), "/node")


def test_bad_values_the_old_code_let_through_to_a_callback_stop_the_start():
    for cls, values, message in (
            (ObuNodeConfig, {"check_period_s": 0.0}, "check_period_s must be > 0"),
            (ObuNodeConfig, {"min_interval_s": 2.0}, "min_interval_s <= max_interval_s"),
            (RadarNodeConfig, {"mount_xyz_m": [1.0, 2.0]}, "mount_xyz_m must be 3"),
            (CameraNodeConfig, {"box_shrink": 0.0}, "box_shrink must be in"),
            (GeoNavTransformConfig, {"antenna_offset_m": [0.0]}, "antenna_offset_m must be 3"),
            (GlobalFrameConfig, {"global_datum_lon_deg": float("nan")}, "needs ~global_datum"),
            (ScenarioNodeConfig, {"wait_for_topics": ["scan:many"]}, "not topic:count"),
            (ScenarioNodeConfig, {"wait_for_topics": ["odom"]}, "unknown"),
            (DvsEventNodeConfig, {"negative_threshold": 0.0}, "negative_threshold must be > 0"),
            (SyntheticObuConfig, {"vehicle_index": 3}, "vehicle_index must be in 0..2"),
            (SyntheticObuConfig, {"rate_hz": 0.0}, "rate_hz must be > 0"),
            (RsuNodeConfig, {"cycle_hz": 0.0}, "cycle_hz must be > 0"),
            (RsuNodeConfig, {"min_cycle_interval_s": 0.5}, "min_cycle_interval_s must be in"),
            (ObuLinkConfig, {"rsu_port": 0}, "rsu_port must be in 1..65535"),
            (TopicBandwidthConfig, {"topics": [], "output": "x"}, "non-empty list"),
            (CarlaBridgeConfig, {"fixed_delta_s": 0.5}, "fixed_delta_s above 0.1")):
        with pytest.raises(ValueError, match=message):
            config_from_dict(cls, dict(REQUIRED.get(cls, {}), **values), "/node")
    assert SyntheticObuConfig(vehicle_index=2).station_id == 3
    assert DvsEventNodeConfig(contrast_threshold=0.2).options().negative_threshold == 0.2


def test_the_config_files_fill_the_node_configs():
    with open(os.path.join(REPO, "config", "obu.yaml")) as f:
        obu = yaml.safe_load(f)
    for section, cls in (("obu", ObuNodeConfig), ("ars408_radar", RadarNodeConfig),
                         ("camera_detector", CameraNodeConfig),
                         ("geo_nav_transform", GeoNavTransformConfig),
                         ("global_frame", GlobalFrameConfig)):
        values = dict(REQUIRED.get(cls, {}), **obu[section])
        assert config_from_dict(cls, values, "/" + section)[1] == [], section
    with open(os.path.join(REPO, "config", "rsu.yaml")) as f:
        rsu, _ = config_from_dict(RsuNodeConfig, yaml.safe_load(f), "/rsu")
    assert rsu.crossing_polygon == [(-2.0, -4.0), (2.0, -4.0), (2.0, 4.0), (-2.0, 4.0)]
    assert rsu.range["default"] == {"radius_m": 50.0, "fov_deg": 360.0}
    with open(os.path.join(REPO, "config", "obu_link.yaml")) as f:
        obu_link = yaml.safe_load(f)
    config_from_dict(ObuLinkConfig, obu_link, "/obu_link")
    for name, values in (("rsu", "rsu.yaml"), ("obu_link", "obu_link.yaml")):
        with open(os.path.join(REPO, "config", values)) as f:
            link, _ = config_from_dict(LinkConfig, dict(yaml.safe_load(f), **REQUIRED[LinkConfig]), "/" + name)
        assert link.max_datagram_bytes == 65000 and link.replay_window == 256, name


def _private_params(config, node):
    """The node's private parameters in a resolved launch config, as the nested dict
    ``rospy.get_param('~')`` returns."""
    prefix = (node.namespace.rstrip("/") + "/" + node.name + "/").replace("//", "/")
    out = {}
    for key, param in config.params.items():
        if key.startswith(prefix):
            *path, leaf = key[len(prefix):].split("/")
            d = out
            for part in path:
                d = d.setdefault(part, {})
            d[leaf] = param.value
    return out


LAUNCHES = [c for p in sorted(glob.glob(os.path.join(REPO, "launch", "*.launch")))
            for c in launch_cases(p)]
LAUNCHES += [c for p in sorted(glob.glob(os.path.join(REPO, "test", "rostest", "*.test")))
             for c in launch_cases(p)]


@pytest.mark.parametrize("case", LAUNCHES, ids=[c.label for c in LAUNCHES])
def test_launch_files_give_each_node_a_valid_config(case):
    import rospkg
    try:
        config = load_config(case.path, case.args)
    except rospkg.ResourceNotFound:
        pytest.skip("a package of this case is not installed")
    for node in list(config.nodes) + list(config.tests):
        if node.package != "v2x_perception" or node.type not in NODE_CONFIGS:
            continue
        cls, also = NODE_CONFIGS[node.type]
        params = _private_params(config, node)
        if str(params.get("global_datum_lat_deg")).lower() == "nan":
            # pioneer3dx's datum args default to nan: the node refuses that (v2x:=true needs them).
            params.update(REQUIRED[GlobalFrameConfig])
        _, unknown = config_from_dict(cls, params, "/" + node.name)
        for other in also:
            _, other_unknown = config_from_dict(other, dict(params, **REQUIRED.get(other, {})), "/" + node.name)
            unknown = sorted(set(unknown) & set(other_unknown))
        assert unknown == [], "%s: unknown %s" % (node.name, unknown)


# --- on a real ROS master ----------------------------------------------------------------------

needs_ros = pytest.mark.skipif(
    not os.path.exists(DEVEL_SETUP) or not shutil.which("rosmaster", path="/usr/bin"),
    reason="needs the built workspace (make build) and rosmaster")

#: (script, node name, private parameters, what the fatal line names).
BAD_STARTS = [
    ("obu_node", "obu", {"check_period_s": -0.02}, "~check_period_s must be > 0"),
    ("dvs_event_node", "dvs", {"window_s": "fast"}, "/dvs/window_s must be float, got 'fast'"),
    ("global_frame_node", "global_frame", {"global_datum_lat_deg": 50.0},
     "needs ~global_datum_lat_deg and ~global_datum_lon_deg"),
    ("scenario_node", "scenario", {"seed": 1.5}, "/scenario/seed must be int, got 1.5"),
    ("synthetic_obu", "perception", {"vehicle_index": 7}, "~vehicle_index must be in 0..2"),
]


def _wait_for(predicate, timeout_s):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.1)
    return predicate()


def _log(log_dir, name):
    paths = glob.glob(os.path.join(log_dir, "%s@*.log" % name))
    if not paths:
        return ""
    with open(paths[0], errors="replace") as f:
        return f.read()


@needs_ros
def test_a_bad_value_ends_the_node_with_one_fatal_line_and_the_reader_warns_about_typos():
    log_dir = tempfile.mkdtemp(prefix="node_params_")
    h = Harness(log_dir)
    try:
        uri = h.master()
        procs = [(h.node(script, name, uri, params), name, expected)
                 for script, name, params, expected in BAD_STARTS]
        # A good start: a typo is warned about, a section (a map) is not, the node keeps running.
        good = h.node("dvs_event_node", "dvs_ok", uri, {"window_s": 0.2, "windw_s": 0.1,
                                                        "section": {"a": 1}})
        # A node with a link: its names and the link's are known, a typo is warned about once.
        link_ok = h.node("obu_link_node", "obu_link_ok", uri, {"station_id": 7, "port": 0, "rsu_port": 47001,
                                                               "replay_window": 64, "rsu_prot": 1})
        assert _wait_for(lambda: all(p.poll() is not None for p, _, _ in procs), 60.0), \
            h.log_tails(8)
        for proc, name, expected in procs:
            text = _log(log_dir, name)
            fatal = [line for line in text.splitlines() if "[FATAL]" in line]
            assert proc.returncode == 1, (name, proc.returncode, text[-2000:])
            assert len(fatal) == 1 and expected in fatal[0], (name, text[-2000:])
            assert "Traceback" not in text, (name, text[-2000:])
        assert _wait_for(lambda: "windw_s" in _log(log_dir, "dvs_ok"), 30.0), h.log_tails(8)
        text = _log(log_dir, "dvs_ok")
        assert "unknown parameter /dvs_ok/windw_s ignored" in text
        assert "section" not in text and "[FATAL]" not in text
        assert good.poll() is None, text
        assert _wait_for(lambda: "listening on" in _log(log_dir, "obu_link_ok"), 30.0), h.log_tails(8)
        text = _log(log_dir, "obu_link_ok")
        assert text.count("unknown parameter") == 1 and "unknown parameter /obu_link_ok/rsu_prot ignored" in text, text
        assert link_ok.poll() is None, text
    finally:
        h.close()
        shutil.rmtree(log_dir, ignore_errors=True)
