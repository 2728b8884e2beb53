"""v2x_perception: dynamic occupancy grids, occupancy prediction and a V2X (OBU/RSU) framework.

Subpackages:

* :mod:`v2x_perception.sim` -- pedestrian-crossing scenario simulator (ROS-free core + rospy node).
* :mod:`v2x_perception.v2x` -- V2X object model and OBU/RSU framework.
* :mod:`v2x_perception.testing` -- helpers for the package's rostest harness.
"""

__version__ = "0.1.0"
