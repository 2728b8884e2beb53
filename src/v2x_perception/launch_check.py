"""Static check of launch files with roslaunch's own loader (no master, nothing started).

For one launch file and a set of ``name:=value`` args, :func:`check_launch` loads it with
``roslaunch.xmlloader.XmlLoader`` exactly as ``roslaunch`` would (args evaluated, ``if``/``unless``
honoured, includes followed, ``rosparam`` files loaded), then resolves every node and test that
would start: its package, its executable, and for ``nodelet load|standalone pkg/Type`` the type
against the ``<nodelet plugin=...>`` export of that package; an rviz ``-d`` config must exist.
A node whose ``if`` is false is never looked at, so a driver that is not installed only counts
when its switch is on. :func:`launch_cases` gives the default case plus one case per boolean arg
that defaults to false (that switch on). Args without a default get the placeholder ``1``.
"""

import dataclasses
import os
import xml.etree.ElementTree as ET
from typing import Dict, List, Optional

#: error kinds
MISSING_PACKAGE, MISSING_EXECUTABLE, NODELET_TYPE, LOAD_ERROR, CONFIG_ERROR, MISSING_FILE = (
    "missing_package", "missing_executable", "nodelet_type", "load_error", "config_error",
    "missing_file")
REQUIRED_ARG_PLACEHOLDER = "1"


@dataclasses.dataclass
class LaunchError:
    kind: str
    message: str
    package: Optional[str] = None

    def __str__(self):
        return "%s: %s" % (self.kind, self.message)


@dataclasses.dataclass
class LaunchCase:
    path: str
    args: Dict[str, str]

    @property
    def label(self):
        on = ",".join("%s:=%s" % kv for kv in sorted(self.args.items())
                      if kv[1] != REQUIRED_ARG_PLACEHOLDER)
        return "%s[%s]" % (os.path.basename(self.path), on or "defaults")


def top_level_args(path):
    """[(name, default or None, has_value)] of the file's own top-level <arg> tags."""
    root = ET.parse(path).getroot()
    return [(a.get("name"), a.get("default"), a.get("value") is not None)
            for a in root.findall("arg")]


def launch_cases(path) -> List[LaunchCase]:
    required = {n: REQUIRED_ARG_PLACEHOLDER for n, d, has_value in top_level_args(path)
                if d is None and not has_value}
    cases = [LaunchCase(path, dict(required))]
    for name, default, _ in top_level_args(path):
        if default is not None and default.strip().lower() == "false":
            cases.append(LaunchCase(path, dict(required, **{name: "true"})))
    return cases


class _Resolver:
    def __init__(self):
        import rospkg
        self.rospkg = rospkg
        self.rospack = rospkg.RosPack()
        self._nodelets = {}

    def package_path(self, pkg):
        try:
            return self.rospack.get_path(pkg)
        except self.rospkg.ResourceNotFound:
            return None

    def nodelet_types(self, pkg):
        """Nodelet class names exported by ``pkg`` (None if it exports no plugin file)."""
        if pkg in self._nodelets:
            return self._nodelets[pkg]
        path = self.package_path(pkg)
        names = None
        if path is not None:
            for export in self.rospack.get_manifest(pkg).exports:
                if export.tag != "nodelet" or "plugin" not in export.attrs:
                    continue
                plugin = export.attrs["plugin"].replace("${prefix}", path)
                names = set() if names is None else names
                if os.path.isfile(plugin):
                    for cls in ET.parse(plugin).getroot().iter("class"):
                        names.add(cls.get("name") or cls.get("type", "").replace("::", "/"))
        self._nodelets[pkg] = names
        return names


def load_config(path, args: Optional[Dict[str, str]] = None):
    """``path`` loaded with ``args`` as ``roslaunch`` would (a ``ROSLaunchConfig``: ``.nodes``,
    ``.tests``); raises ``rospkg.ResourceNotFound`` for a ``$(find pkg)`` of a missing package and
    ``roslaunch.core.RLException`` (OSError, ValueError) for other load errors."""
    import roslaunch.config
    import roslaunch.xmlloader

    config = roslaunch.config.ROSLaunchConfig()
    loader = roslaunch.xmlloader.XmlLoader(resolve_anon=True)
    loader.ignore_unset_args = False   # as roslaunch.config.load_config_default sets it
    argv = ["%s:=%s" % kv for kv in sorted((args or {}).items())]
    loader.load(path, config, core=False, argv=argv, verbose=False)
    return config


def check_launch(path, args: Optional[Dict[str, str]] = None, resolver=None) -> List[LaunchError]:
    """Errors of ``path`` launched with ``args`` ([] = it would start)."""
    import roslaunch.core
    import roslib.packages
    import rospkg

    resolver = resolver or _Resolver()
    try:
        config = load_config(path, args)
    except rospkg.ResourceNotFound as exc:
        return [LaunchError(MISSING_PACKAGE, "$(find %s): package not found" % exc, str(exc))]
    except (roslaunch.core.RLException, OSError, ValueError) as exc:
        return [LaunchError(LOAD_ERROR, str(exc))]
    errors = [LaunchError(CONFIG_ERROR, err) for err in config.config_errors]
    for node in list(config.nodes) + list(config.tests):
        where = "node %s (%s/%s)" % (node.name, node.package, node.type)
        if resolver.package_path(node.package) is None:
            errors.append(LaunchError(MISSING_PACKAGE, "%s: package %s not found"
                                      % (where, node.package), node.package))
            continue
        try:
            found = roslib.packages.find_node(node.package, node.type, rospack=resolver.rospack)
        except roslib.packages.ROSPkgException as exc:
            found, why = [], str(exc)
        else:
            why = "no such executable"
        if not found:
            errors.append(LaunchError(MISSING_EXECUTABLE, "%s: %s" % (where, why), node.package))
            continue
        words = (node.args or "").split()
        if node.package == "nodelet" and node.type == "nodelet" and len(words) >= 2 \
                and words[0] in ("load", "standalone"):
            errors.extend(_check_nodelet_type(words[1], where, resolver))
        if node.package == "rviz" and "-d" in words[:-1]:
            cfg = words[words.index("-d") + 1]
            if not os.path.isfile(cfg):
                errors.append(LaunchError(MISSING_FILE, "%s: rviz config %s does not exist"
                                          % (where, cfg)))
    return errors


def _check_nodelet_type(nodelet_type, where, resolver):
    pkg = nodelet_type.split("/", 1)[0]
    if "/" not in nodelet_type:
        return [LaunchError(NODELET_TYPE, "%s: nodelet type %r is not pkg/Class" % (where,
                                                                                  nodelet_type))]
    if resolver.package_path(pkg) is None:
        return [LaunchError(MISSING_PACKAGE, "%s: package %s of nodelet %s not found"
                            % (where, pkg, nodelet_type), pkg)]
    exported = resolver.nodelet_types(pkg)
    if exported is None:
        return [LaunchError(NODELET_TYPE, "%s: package %s exports no nodelet plugins (no "
                            "<nodelet plugin=...> in its package.xml)" % (where, pkg))]
    if nodelet_type not in exported:
        return [LaunchError(NODELET_TYPE, "%s: nodelet %s is not exported by %s (its plugin "
                            "file has: %s)" % (where, nodelet_type, pkg,
                                               ", ".join(sorted(exported)) or "nothing"))]
    return []


def main(argv=None):
    """``launch_check FILE...``: every case of every file; exit status 1 on any error."""
    import argparse
    ap = argparse.ArgumentParser(description="Static check of launch files (all switch cases).")
    ap.add_argument("files", nargs="+")
    args = ap.parse_args(argv)
    resolver, failed = _Resolver(), 0
    for path in args.files:
        for case in launch_cases(path):
            errors = check_launch(case.path, case.args, resolver)
            print("%-60s %s" % (case.label, "ok" if not errors else "%d error(s)" % len(errors)))
            for e in errors:
                print("    " + str(e))
            failed += bool(errors)
    return 1 if failed else 0
