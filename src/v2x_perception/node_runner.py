"""How every long-running rospy node of the package starts: init, construct, spin.

A node that cannot start from its configuration (a bad parameter, a missing key file, a port in
use) ends with one fatal log line naming the node and exit code 1, not a traceback.
"""
import dataclasses

import rospy

#: Exceptions that mean "this configuration cannot run" (IOError is OSError).
CONFIG_ERRORS = (ValueError, OSError)


def run_node(name, node_class):
    """``rospy.init_node(name)``, ``node_class()``, ``rospy.spin()``."""
    rospy.init_node(name)
    try:
        node = node_class()
    except CONFIG_ERRORS as exc:
        rospy.logfatal("%s: %s", name, exc)
        raise SystemExit(1)
    rospy.spin()
    return node


def config_from_dict(cls, values, where, **fixed):
    """A config dataclass from a parameter dict: field names are the parameter names; each value
    is converted to its field's type (int, float, bool, str) or a ValueError names the parameter,
    so that a bad value stops the node at start; unknown keys are listed (a typo) and ignored;
    ``fixed`` fields are set by the node. The dataclass's own ``__post_init__`` checks run too."""
    fields = {f.name: f for f in dataclasses.fields(cls)}
    values = dict(values or {})
    unknown = sorted(set(values) - set(fields))
    kwargs = {}
    for name, value in values.items():
        if name not in fields:
            continue
        kind = fields[name].type
        kind = {"int": int, "float": float, "bool": bool, "str": str}.get(kind, kind)
        if kind in (int, float, bool, str):
            ok = (isinstance(value, bool) if kind is bool else
                  isinstance(value, (int, float)) and not isinstance(value, bool) if kind is float else
                  isinstance(value, int) and not isinstance(value, bool) if kind is int else
                  isinstance(value, str))
            if not ok:
                raise ValueError("%s/%s must be %s, got %r" % (where, name, kind.__name__, value))
            value = kind(value)
        kwargs[name] = value
    kwargs.update(fixed)
    return cls(**kwargs), unknown


def config_from_params(cls, ns, **fixed):
    """:func:`config_from_dict` on the parameters under ``ns`` (e.g. ``~fusion``); unknown keys warn."""
    config, unknown = config_from_dict(cls, rospy.get_param(ns, {}), rospy.resolve_name(ns), **fixed)
    for key in unknown:
        rospy.logwarn("unknown parameter %s/%s ignored", rospy.resolve_name(ns), key)
    return config
