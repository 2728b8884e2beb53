"""Roadside unit (RSU) and the OBU<->RSU link (issue 8).

ROS-free modules (importable and testable without a master or a built workspace):

* :mod:`.security` -- ECDSA P-256 station keys and the trust store.
* :mod:`.envelope` -- the versioned, signed wire format and the receive-side checks.
* :mod:`.transport` -- UDP endpoint, secure link (sign/verify/segment) and a lossy relay for tests.
* :mod:`.batch` -- struct-of-arrays object batches the vectorised RSU core works on.
* :mod:`.list_codec` -- V2XObjectList payloads straight from/to batches (genpy's exact bytes).
* :mod:`.compact_codec` -- V2XCompactObjectList, the link's object lists (one datagram per 200
  objects), from/to batches and from/to V2XObjectList.
* :mod:`.link_process` -- the RSU's link (verify, reassemble, parse; sign and send) in a child
  process.
* :mod:`.polar_filter` -- the paper's polar (r, theta) range filter and global<->local frames.
* :mod:`.fusion` -- multi-vehicle fusion (chi-square gating, Covariance Intersection, stable ids).
* :mod:`.traffic_optimizer` -- pedestrian-phase signal control of the crossing.
* :mod:`.recommender` -- per-vehicle PROCEED / SLOW_DOWN / STOP advisories.

rospy layer: :mod:`.rsu_node`, :mod:`.obu_link_node`, :mod:`.ros_link`.
"""
