"""Roadside unit (RSU, issue 8): what it does with the OBUs' lists (the link is
:mod:`v2x_perception.link`, the object batches :mod:`v2x_perception.v2x.batch`).

ROS-free modules (importable and testable without a master or a built workspace):

* :mod:`.polar_filter` -- the paper's polar (r, theta) range filter and global<->local frames.
* :mod:`.fusion` -- multi-vehicle fusion (chi-square gating, Covariance Intersection, stable ids).
* :mod:`.traffic_optimizer` -- pedestrian-phase signal control of the crossing.
* :mod:`.recommender` -- per-vehicle PROCEED / SLOW_DOWN / STOP advisories.
* :mod:`.cycle` -- one RSU cycle: fuse, filter per vehicle, localise, advise (the node sends it).

rospy layer: :mod:`.rsu_node`.
"""
