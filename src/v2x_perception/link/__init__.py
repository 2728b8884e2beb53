"""The OBU <-> RSU link (issue 8): everything between an object list on a vehicle and the RSU's
fusion, and back. ROS-free modules (importable and testable without a master):

* :mod:`.security` -- ECDSA P-256 station keys and the trust store.
* :mod:`.envelope` -- the versioned, signed wire format and the receive-side checks.
* :mod:`.transport` -- UDP endpoint, secure link (sign/verify/segment), addresses.
* :mod:`.mqtt` -- the same link through an MQTT broker (issue 22): endpoint, topics, broker config.
* :mod:`.tiles` -- RSUs sharded by square tiles of the global frame; home tiles of vehicles.
* :mod:`.compact_codec` -- V2XCompactObjectList, the link's object lists (one datagram per 200
  objects): written from batches and from a V2XObjectList message, read into batches (the
  V2XObjectList the OBU republishes is written by :mod:`v2x_perception.v2x.list_writer`).
* :mod:`.link_process` -- the RSU's link (verify, reassemble, parse; sign and send) in a child
  process.
* :mod:`.keygen` -- station key pairs (``v2x_keygen``).

rospy layer: :mod:`.ros_link` (the link of a node: parameters, receive thread or link process,
diagnostics) and :mod:`.obu_link_node` (the vehicle's side).
"""
