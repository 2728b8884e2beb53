# One perceived object of a V2X object list (OBU -> RSU, RSU -> OBU).
# Fields follow the ETSI Collective Perception Message's PerceivedObject (TS 103 324) so that a
# CPM encoder can be added without changing this message. Frame: the enclosing list's header.frame_id.

# Sender-local object id, stable while the sender tracks the object.
uint32 object_id

# Time of the measurement this object state refers to (CPM measurementDeltaTime, absolute here).
time measurement_time

# Object class (CPM classification), with its confidence in [0, 1].
uint8 classification
uint8 CLASS_UNKNOWN=0
uint8 CLASS_PEDESTRIAN=1
uint8 CLASS_BICYCLE=2
uint8 CLASS_VEHICLE=3
float32 classification_confidence

# Position [m] and yaw (orientation about z) in the list's frame. Covariance is the standard
# 6x6 row-major (x, y, z, rot_x, rot_y, rot_z) [m^2, rad^2]; -1 in [0] means unknown.
geometry_msgs/PoseWithCovariance pose

# Velocity over ground [m/s] in the list's frame (not relative to the sender), with covariance
# [(m/s)^2] in the same 6x6 layout.
geometry_msgs/TwistWithCovariance velocity

# Bounding box size [m]: x = length (along yaw), y = width, z = height; 0 where unknown.
geometry_msgs/Vector3 dimensions

# Sensors that contributed (bit mask, CPM sensorIdList).
uint8 source_sensors
uint8 SENSOR_RADAR=1
uint8 SENSOR_CAMERA=2
uint8 SENSOR_LIDAR=4
uint8 SENSOR_V2X=8

# Probability that the object exists, in [0, 1] (CPM objectPerceptionQuality / 15).
float32 existence_confidence

# Ids of the station's objects this one was fused from, as "station_id:object_id" (RSU output only).
string[] source_ids
