"""Vehicle onboard unit (OBU): the three sections of the paper's Fig. 1.

ROS-free modules (importable and testable without rospy or a built workspace):

* :mod:`~v2x_perception.obu.geodesy` -- WGS-84 <-> local Cartesian ENU (pyproj), frame algebra.
* :mod:`~v2x_perception.obu.ars408` -- Continental ARS408-21 object-list CAN decoder, cycle
  assembler and ego-motion compensation.
* :mod:`~v2x_perception.obu.detectors` -- pluggable image detectors (HOG people, YOLOv5 ONNX).
* :mod:`~v2x_perception.obu.camera_model` -- sensor_msgs/Image <-> numpy, pinhole back-projection.
* :mod:`~v2x_perception.obu.rate_policy` -- ETSI CAM/CPM-style send-rate policy.
* :mod:`~v2x_perception.obu.object_list_builder` -- sensor objects -> one global V2X object list.

rospy modules (thin node classes): :mod:`gps_nodes`, :mod:`radar_node`, :mod:`camera_node`,
:mod:`obu_node`.
"""
