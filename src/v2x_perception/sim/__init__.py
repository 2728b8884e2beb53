"""Pedestrian-crossing scenario simulator (project issue 3).

ROS-free modules (importable without a ROS master or rospy):

* :mod:`.geometry` -- exact, vectorised 2D ray casting against segments, circles and ellipses.
* :mod:`.scenario` -- scenario dataclasses, YAML loading/validation and motion models.
* :mod:`.lidar` -- 2D lidar model (beam angles, Gaussian range noise, dropouts, range limits).
* :mod:`.raster` -- rasterisation of the world into a boolean grid and grid comparison metrics.
* :mod:`.simulator` -- steps a scenario and produces one :class:`~.simulator.Frame` per scan.
* :mod:`.topview` -- matplotlib (Agg) top-view PNG renderer.

ROS glue: :mod:`.node` (the rospy ``scenario_node``); it imports rospy itself.
"""
