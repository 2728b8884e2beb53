"""The cooperative scene of the paper (issue 15): two simulated vehicles with the real grid,
prediction, OBU and link nodes, and the RSU, each station on its own ROS master.

* :mod:`.recorder` -- ``v2x_scene_recorder``, on a vehicle's master: what it perceives.
* :mod:`.scene` -- ``v2x_cooperative_demo``: runs the scene with the link on and off.
* :mod:`.report` -- the metrics (V2X gain, position error, latency, duplicates) and the picture.
"""
