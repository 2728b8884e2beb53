"""The tunables (src/v2x_perception/tunables.py) are the one source of cfg/*.cfg and of the
README's "Run-time tuning" tables; the README's parameter tables give the same defaults."""
import os
import re
import subprocess

import pytest

from v2x_perception.tunables import CONFIGS, update_readme

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
README = open(os.path.join(REPO, "README.md")).read()


def test_readme_tables_are_generated_from_the_tunables():
    assert update_readme(README) == README, "run tools/tunables-table --write"
    assert subprocess.run([os.path.join(REPO, "tools", "tunables-table")]).returncode == 0


@pytest.mark.parametrize("cfg", sorted(CONFIGS))
def test_every_cfg_reads_its_tunables(cfg):
    text = open(os.path.join(REPO, "cfg", cfg + ".cfg")).read()
    assert 'CONFIGS["%s"]' % cfg in text and "add_to(gen" in text
    names = [t.name for t in CONFIGS[cfg][1]]
    assert len(names) == len(set(names))
    for t in CONFIGS[cfg][1]:
        assert t.type == "bool" or t.min <= t.default <= t.max, t.name


def _readme_defaults(nodelet):
    """name -> default column of the parameter tables in the nodelet's README section (rows of
    several names split)."""
    start = README.index("### %s (" % nodelet)
    section = README[start:README.index("\n### ", start + 1)]
    out = {}
    for row in re.findall(r"^\| (`[^|]+`) \| (?:double|int|bool|string)[^|]* \| ([^|]+) \|", section, re.M):
        names = re.findall(r"`([a-z0-9_]+)`", row[0])
        values = [v.strip() for v in row[1].split(",")]
        if len(values) == len(names):
            out.update(zip(names, values))
    return out


def test_readme_parameter_tables_give_the_declared_defaults():
    checked = 0
    for cfg, (nodelet, tunables) in CONFIGS.items():
        readme = _readme_defaults(nodelet)
        for t in tunables:
            if t.name not in readme:
                continue
            value = readme[t.name]
            if t.type == "bool":
                assert value == ("true" if t.default else "false"), t.name
            else:
                assert float(value) == pytest.approx(t.default), t.name
            checked += 1
    assert checked >= 40  # most of them are in the README's tables
