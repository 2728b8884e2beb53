"""How every long-running rospy node of the package starts: init, construct, spin.

A node that cannot start from its configuration (a bad parameter, a missing key file, a port in
use) ends with one fatal log line naming the node and exit code 1, not a traceback.
"""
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
