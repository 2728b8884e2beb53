"""How every long-running rospy node of the package starts: init, construct, spin; and how it
reads its parameters: once, in its constructor, into a config dataclass whose field names are
the parameter names and whose defaults are the parameters' (:func:`config_from_params`).

A node that cannot start from its configuration (a bad parameter, a missing key file, a port in
use) ends with one fatal log line naming the node and exit code 1, not a traceback.
"""
import dataclasses
import typing

import rospy

#: Exceptions that mean "this configuration cannot run" (IOError is OSError).
CONFIG_ERRORS = (ValueError, OSError)


def start_node(name, node_class):
    """``rospy.init_node(name)`` and ``node_class()``: a configuration error ends the process
    with one fatal line (exit code 1)."""
    rospy.init_node(name)
    try:
        return node_class()
    except CONFIG_ERRORS as exc:
        rospy.logfatal("%s: %s", name, exc)
        raise SystemExit(1)


def run_node(name, node_class):
    """:func:`start_node`, then ``rospy.spin()``."""
    node = start_node(name, node_class)
    rospy.spin()
    return node


def _checked(kind, value, where):
    """``value`` as ``kind`` (a field's resolved type) or a ValueError naming ``where``: int,
    float (an int is taken), bool and str exactly (no 0 for false, no "1.5" for a number);
    ``list``/``List[X]`` and ``tuple``/``Tuple[X, ...]`` from a list, each item checked as X;
    ``dict``/``Dict[K, V]`` from a dict, each value checked as V; ``Optional[X]`` also None;
    any other type as it is (the dataclass's own checks see it)."""
    origin, args = typing.get_origin(kind), typing.get_args(kind)
    if origin is typing.Union:
        if value is None and type(None) in args:
            return None
        rest = [a for a in args if a is not type(None)]
        if len(rest) == 1:
            return _checked(rest[0], value, where)
        return value
    if kind in (int, float, bool, str):
        ok = (isinstance(value, bool) if kind is bool else
              isinstance(value, (int, float)) and not isinstance(value, bool) if kind is float else
              isinstance(value, int) and not isinstance(value, bool) if kind is int else
              isinstance(value, str))
        if not ok:
            raise ValueError("%s must be %s, got %r" % (where, kind.__name__, value))
        return kind(value)
    container = origin or kind
    if container in (list, tuple):
        if not isinstance(value, (list, tuple)):
            raise ValueError("%s must be a list, got %r" % (where, value))
        items = args[:1] if container is list or (len(args) == 2 and args[1] is Ellipsis) else args
        if items and container is tuple and len(items) > 1 and len(items) != len(value):
            raise ValueError("%s must be a list of %d, got %r" % (where, len(items), value))
        if items:
            value = [_checked(items[min(i, len(items) - 1)], v, "%s[%d]" % (where, i))
                     for i, v in enumerate(value)]
        return container(value)
    if container is dict:
        if not isinstance(value, dict):
            raise ValueError("%s must be a map, got %r" % (where, value))
        if args:
            value = {k: _checked(args[1], v, "%s/%s" % (where, k)) for k, v in value.items()}
        return dict(value)
    return value


def _field_types(cls):
    """The fields' types, resolved (``from __future__ import annotations`` makes them strings)."""
    try:
        hints = typing.get_type_hints(cls)
    except Exception:    # a name the module does not import: only the plain names then
        hints = {}
    plain = {"int": int, "float": float, "bool": bool, "str": str, "list": list, "dict": dict}
    return {f.name: hints.get(f.name, plain.get(f.type, f.type)) for f in dataclasses.fields(cls)}


def config_from_dict(cls, values, where, **fixed):
    """A config dataclass from a parameter dict: field names are the parameter names; each value
    is checked against its field's type (:func:`_checked`: int, float, bool, str, lists, maps,
    Optional) or a ValueError names the parameter, so that a bad value stops the node at start;
    unknown keys are listed (a typo) and ignored, except maps without a field of their name: the
    sections other configs read (``~fusion``); a field without a default is required; ``fixed``
    fields are set by the node. The dataclass's own ``__post_init__`` checks run too."""
    types = _field_types(cls)
    values = dict(values or {})
    unknown = sorted(k for k, v in values.items() if k not in types and not isinstance(v, dict))
    kwargs = {name: _checked(types[name], value, "%s/%s" % (where.rstrip("/"), name))
              for name, value in values.items() if name in types and name not in fixed}
    kwargs.update(fixed)
    missing = [f.name for f in dataclasses.fields(cls) if f.name not in kwargs and
               f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING]
    if missing:
        raise ValueError("%s is required" % ", ".join("%s/%s" % (where.rstrip("/"), name)
                                                      for name in missing))
    return cls(**kwargs), unknown


def config_from_params(cls, ns="~", also_read_by=(), **fixed):
    """:func:`config_from_dict` on the parameters under ``ns``: a section (``~fusion``) or, by
    default, the node's private parameters (``~``: each field ``x`` from ``~x``, the sections in
    there left to their own configs). Unknown keys warn, except the fields of the config classes
    ``also_read_by`` (other code of the node that reads its own names from the same namespace)."""
    where = rospy.get_name() if ns == "~" else rospy.resolve_name(ns)
    config, unknown = config_from_dict(cls, rospy.get_param(ns, {}), where, **fixed)
    known = {f.name for other in also_read_by for f in dataclasses.fields(other)}
    for key in unknown:
        if key not in known:
            rospy.logwarn("unknown parameter %s/%s ignored", where, key)
    return config
