"""v2x_perception: dynamic occupancy grids, occupancy prediction and a V2X (OBU/RSU) framework.

Subpackages:

* :mod:`v2x_perception.sim` -- pedestrian-crossing scenario simulator (ROS-free core + rospy node).
* :mod:`v2x_perception.v2x` -- the shared V2X object model, its message conversions, object
  batches and the fast V2XObjectList writer.
* :mod:`v2x_perception.obu` -- the vehicle onboard unit: GPS frames, ARS408 radar, camera, object list.
* :mod:`v2x_perception.rsu` -- the roadside unit: fusion, polar filter, signal, recommender, node.
* :mod:`v2x_perception.link` -- the OBU <-> RSU link: keys, signed envelopes, UDP, the compact
  codec, the link process, the ROS link nodes.
* :mod:`v2x_perception.demo` -- the V2X demo (synthetic crossing world).
* :mod:`v2x_perception.coop` -- the cooperative three-master scene (recorder, runner, report).
* :mod:`v2x_perception.prediction_eval` -- evaluation of the occupancy prediction (baselines, metrics, Fig. 7).
* :mod:`v2x_perception.dvs` -- DVS (event camera) model from frames.
* :mod:`v2x_perception.carla_bridge` -- Carla software in the loop.
* :mod:`v2x_perception.testing` -- test scaffolding (rostest helpers, stations on their own
  masters, lossy relay, the version-1 list parser of the benchmark).
"""

__version__ = "0.1.0"
