# One object of a V2XCompactObjectList: the wire form of a V2XObject on the OBU<->RSU link.
# Fixed size (146 bytes serialised), so a list is one block of records the RSU writes and reads
# with numpy. It carries what the V2X object model holds (planar covariances, no z/roll/pitch
# terms); class and sensor constants are those of V2XObject. Frame: the enclosing list's
# header.frame_id.

# Sender-local object id (V2XObject.object_id).
uint32 object_id
# Time of the measurement this state refers to.
time measurement_time
# V2XObject.CLASS_* and its confidence in [0, 1].
uint8 classification
float32 classification_confidence
# Position [m] and yaw about z [rad].
float64 x
float64 y
float64 z
float64 yaw
# Planar position covariance (xx, xy, yy) [m^2], symmetric.
float64[3] position_covariance
# Velocity over ground [m/s].
float64 vx
float64 vy
# Planar velocity covariance (xx, xy, yy) [(m/s)^2], symmetric.
float64[3] velocity_covariance
# Bounding box [m]: length (along yaw), width, height; 0 where unknown.
float64[3] dimensions
# V2XObject.SENSOR_* bit mask.
uint8 source_sensors
# Probability that the object exists, in [0, 1].
float32 existence_confidence
# Number of this object's entries in the list's source_station_ids / source_object_ids.
uint32 source_count
