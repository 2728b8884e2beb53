"""Every launch file in launch/ loads with roslaunch's own loader and resolves, in its default
case and with each boolean switch (default false) on; optional drivers that are not installed may
only be missing when their switch is on. Plus the checker itself on small launch files."""
import glob
import os

import pytest

from v2x_perception.launch_check import (LOAD_ERROR, MISSING_EXECUTABLE, MISSING_FILE,
                                         MISSING_PACKAGE, NODELET_TYPE, check_launch,
                                         launch_cases)

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
LAUNCH_FILES = sorted(glob.glob(os.path.join(REPO, "launch", "*.launch")))
CASES = [c for path in LAUNCH_FILES for c in launch_cases(path)]


def test_launch_files_are_found():
    names = {os.path.basename(p) for p in LAUNCH_FILES}
    assert {"pioneer3dx.launch", "static_mapping.launch", "sil.launch",
            "dynamic_grid.launch"} <= names


@pytest.mark.parametrize("case", CASES, ids=[c.label for c in CASES])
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
                                             "gmapping", "rviz"}
    assert switches["static_mapping.launch"] == {"depth_to_points", "rviz"}
    assert switches["sil.launch"] == {"rviz"}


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
