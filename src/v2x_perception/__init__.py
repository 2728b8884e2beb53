"""v2x_perception: dynamic occupancy grids, occupancy prediction and a V2X (OBU/RSU) framework.

Subpackages:

* :mod:`v2x_perception.sim` -- pedestrian-crossing scenario simulator (ROS-free core + rospy node).
* :mod:`v2x_perception.v2x` -- the shared V2X object model and its message conversions.
* :mod:`v2x_perception.obu` -- the vehicle onboard unit: GPS frames, ARS408 radar, camera, object list.
* :mod:`v2x_perception.rsu` -- the roadside unit and the OBU <-> RSU link.
* :mod:`v2x_perception.coop` -- the cooperative three-master scene (recorder, runner, report).
* :mod:`v2x_perception.prediction_eval` -- evaluation of the occupancy prediction (baselines, metrics, Fig. 7).
* :mod:`v2x_perception.dvs` -- DVS (event camera) model from frames.
* :mod:`v2x_perception.carla_bridge` -- Carla software in the loop.
* :mod:`v2x_perception.testing` -- helpers for the package's rostest harness.
"""

__version__ = "0.1.0"
