"""tools/debian-packages.txt brings everything the project uses (v2x_perception.debian_deps), and
the check finds a gap even on a machine that has the missing package installed by hand: today's
list without the two packages a fresh machine missed (rosbash for rosrun,
python3-visualization-msgs for visualization_msgs) fails naming both. Plus the parsers on small
inputs."""
import os
import shutil

import pytest

from v2x_perception import debian_deps as dd

needs_debian = pytest.mark.skipif(shutil.which("dpkg-query") is None or
                                  shutil.which("apt-cache") is None,
                                  reason="not a Debian system (no dpkg-query / apt-cache)")


def _installed():
    import subprocess
    out = subprocess.run(["dpkg-query", "-W", "-f", "${Package} ${Status}\n"],
                         stdout=subprocess.PIPE, text=True).stdout
    return {line.split()[0] for line in out.splitlines() if line.endswith("install ok installed")}


@needs_debian
def test_the_list_is_complete():
    problems = dd.check()
    assert problems == [], "tools/debian-packages.txt is incomplete:\n" + "\n".join(map(str, problems))


@needs_debian
def test_the_list_without_rosbash_and_visualization_msgs_fails_naming_both(tmp_path):
    """The machine here has both installed (make test installs the list), as CI's machine had:
    the check still fails, because it asks the list, not the machine."""
    have = _installed()
    assert {"rosbash", "python3-visualization-msgs"} <= have, "make deps installs the list first"
    reduced = tmp_path / "debian-packages.txt"
    reduced.write_text("".join(p + "\n" for p in dd.read_list(dd.PACKAGE_LIST)
                               if p not in ("rosbash", "python3-visualization-msgs")))
    problems = dd.check(str(reduced))
    by_package = {}
    for p in problems:
        by_package.setdefault(p.package, []).append(p)
    assert set(by_package) == {"rosbash", "python3-visualization-msgs"}, \
        "\n".join(map(str, problems))
    rosrun = [p for p in by_package["rosbash"] if p.use.name == "rosrun"]
    assert rosrun and "tools/run-demo" in rosrun[0].use.where
    vis = [p for p in by_package["python3-visualization-msgs"]
           if p.use.name == "visualization_msgs"]
    assert vis and "test/rostest/test_static_mapping_nodelet.py" in vis[0].use.where
    text = str(vis[0])
    assert "add python3-visualization-msgs to tools/debian-packages.txt" in text


@needs_debian
def test_closure_follows_depends_not_recommends():
    closure = dd.dependency_closure(["python3-rospy"])
    assert "python3-rosgraph" in closure        # python3-rospy Depends: python3-rosgraph
    assert "python3-rospy" in closure
    assert "rviz" not in closure


@needs_debian
def test_owners_handle_merged_usr_and_alternatives():
    rm = shutil.which("rm", path=dd.TOOLS_PATH)
    assert dd.owners([rm])[rm] == {"coreutils"}
    assert dd.owners(["/no/such/file"])["/no/such/file"] == set()


def commands(script, functions=()):
    return [c for c, _ in dd.shell_commands(script, set(functions))]


def test_shell_commands_in_command_position_only():
    assert commands('echo "x" | grep -q y && sort -u a > out.txt; tail -3 b') == \
        ["grep", "sort", "tail"]
    assert commands('x=$(dirname "$0")/y; cd "$(basename "$x")"') == ["dirname", "basename"]
    assert commands("n=$((SECONDS - t0))\nexport A=1 B=2\nA=1 make all") == ["make"]


def test_shell_wrappers_variables_and_functions():
    script = ('sudo_cmd=""\n[ "$(id -u)" -eq 0 ] || sudo_cmd="sudo"\n'
              '$sudo_cmd apt-get update -qq\n'
              'step "simulate" roslaunch --screen pkg x.launch\n'
              'exec 9>"$REPO/lock"; flock 9\n'
              'reindex() { [ -f "$1" ] || rosbag reindex "$1"; }\nreindex a.bag\n'
              '"$bin" --gtest_output=xml\ntools/build -j2\n')
    assert commands(script, {"step"}) == ["id", "sudo", "apt-get", "roslaunch", "flock", "rosbag"]


def test_shell_syntax_that_is_not_a_command():
    script = ('for entry in "$REPO"/* a b; do\n  case "$name" in build|.git) continue ;; esac\n'
              '  ln -sfn a b\ndone\n'
              'args=(-q -p no:x)\nargs+=(-k "$f")\nmissing=()\n'
              'if [[ "$n" != *"$f"* ]]; then rm -f x; fi\n'
              'find "$p" -maxdepth 1 -type l ! -exec test -e {} \\; -delete\n'
              '/usr/bin/python3 - "$out" <<\'PY\'\nimport json\nprint(json)\nPY\n'
              'echo done  # sort is mentioned in a comment\n'
              'mkdir -p a \\\n  b && touch c\n')
    assert commands(script) == ["ln", "rm", "find", "/usr/bin/python3", "mkdir", "touch"]


def test_makefile_recipes(tmp_path):
    text = "all: build\n\nbuild: deps\n\t@mkdir -p build\n\t@tools/step \"x\" tools/build\n" \
           "demo:\n\t@tools/step \"demo ($(SCENARIO))\" tools/run-demo $(SCENARIO)\nclean:\n\trm -rf build\n"
    assert [c for c, _ in dd.makefile_commands(text, set())] == ["mkdir", "rm"]


def test_python_uses_and_commands(tmp_path):
    (tmp_path / "src").mkdir()
    (tmp_path / "test" / "python").mkdir(parents=True)
    (tmp_path / "test" / "python" / "helper_mod.py").write_text("")
    code = ("import os, json\nimport numpy as np\nfrom yaml import safe_load\n"
            "from v2x_perception.sim import node\nimport helper_mod\nfrom . import rel\n"
            "import subprocess, shutil\nsubprocess.run(['xwd', '-root'])\n"
            "subprocess.Popen(('Xvfb', ':1'))\nshutil.which('convert')\n"
            "subprocess.run([sys.executable, 'x'])\nsubprocess.run(cmd)\n")
    f = tmp_path / "test" / "python" / "test_x.py"
    f.write_text(code)
    uses = dd.python_uses(str(tmp_path))
    assert [(u.name, u.where) for u in uses] == [("numpy", "test/python/test_x.py:2"),
                                                 ("yaml", "test/python/test_x.py:3")]
    assert [c for c, _ in dd.python_commands(str(f))] == ["xwd", "Xvfb", "convert"]


def test_python_scripts_without_extension_are_scanned(tmp_path):
    scripts = tmp_path / "scripts"
    scripts.mkdir()
    (scripts / "node").write_text("#!/usr/bin/python3\nimport rospy\n")
    (scripts / "tool").write_text("#!/bin/bash\nimport rospy\n")
    assert [u.name for u in dd.python_uses(str(tmp_path))] == ["rospy"]


def test_header_uses_skip_own_headers(tmp_path):
    (tmp_path / "src").mkdir()
    (tmp_path / "src" / "a.cpp").write_text(
        '#include <vector>\n#include "local.hpp"\n  #  include <pcl/point_types.h>\n'
        '#include <v2x_perception/TrackedObject.h>\n')
    assert [(u.name, u.where) for u in dd.header_uses(str(tmp_path))] == \
        [("vector", "src/a.cpp:1"), ("pcl/point_types.h", "src/a.cpp:3")]


def test_optional_declarations(tmp_path):
    ok = tmp_path / "ok.txt"
    ok.write_text("# c\npython-module carla  # why\n\ncommand sudo\n")
    assert dd.read_optional(str(ok)) == {("python-module", "carla"), ("command", "sudo")}
    bad = tmp_path / "bad.txt"
    bad.write_text("python_module carla\n")
    with pytest.raises(ValueError, match="bad.txt:1"):
        dd.read_optional(str(bad))
    assert ("python-module", "carla") in dd.read_optional()   # the project's own file parses


def test_problem_message_names_use_place_and_fix():
    p = dd.Problem(dd.Use(dd.COMMAND, "rosrun", "tools/run-demo:26"), "x is in rosbash", "rosbash")
    assert str(p) == ("command rosrun (used in tools/run-demo:26): x is in rosbash; "
                      "add rosbash to tools/debian-packages.txt")
    q = dd.Problem(dd.Use(dd.PYTHON_MODULE, "foo", "a.py:1"), "not found on this machine")
    assert "apt-file search" in str(q) and "optional-dependencies.txt" in str(q)
