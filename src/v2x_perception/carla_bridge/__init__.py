"""Carla simulator bridge for software-in-the-loop runs of the paper's scene.

* :mod:`.conversions` -- Carla buffers and poses -> ROS conventions, crossing layout (no carla,
  no ROS: tested on synthetic buffers).
* :mod:`.scene` -- the scene on a Carla server through the ``carla`` Python API (0.9.x).
* :mod:`.node` -- the rospy node ``carla_bridge``.
"""
