# One object of a Continental ARS408-21 object list, its 0x60B/0x60C/0x60D frames joined by
# Obj_ID. Frame: the enclosing RadarObjectArray's header.frame_id (the radar frame).

# Obj_ID [0..255]: stable while the radar tracks the object, then reused.
uint32 id

# Obj_DynProp (meaningful only when the radar receives ego speed/yaw rate on 0x300/0x301).
uint8 dynamic_property
uint8 DYN_MOVING=0
uint8 DYN_STATIONARY=1
uint8 DYN_ONCOMING=2
uint8 DYN_STATIONARY_CANDIDATE=3
uint8 DYN_UNKNOWN=4
uint8 DYN_CROSSING_STATIONARY=5
uint8 DYN_CROSSING_MOVING=6
uint8 DYN_STOPPED=7

# Obj_Class (0x60D); CLASS_POINT when no 0x60D frame arrived.
uint8 object_class
uint8 CLASS_POINT=0
uint8 CLASS_CAR=1
uint8 CLASS_TRUCK=2
uint8 CLASS_PEDESTRIAN=3
uint8 CLASS_MOTORCYCLE=4
uint8 CLASS_BICYCLE=5
uint8 CLASS_WIDE=6

# Obj_MeasState (0x60C); MEAS_UNKNOWN when no 0x60C frame arrived. Raw 6 and 7 (undefined by
# Continental) are published as they are, never as MEAS_DELETED (the node counts them).
uint8 measurement_state
uint8 MEAS_DELETED=0
uint8 MEAS_NEW=1
uint8 MEAS_MEASURED=2
uint8 MEAS_PREDICTED=3
uint8 MEAS_DELETED_FOR_MERGE=4
uint8 MEAS_NEW_FROM_MERGE=5
uint8 MEAS_UNKNOWN=255

# Probability of existence in [0, 1]: the lower bound of the Obj_ProbOfExist class
# (0, 0.25, 0.5, 0.75, 0.9, 0.99, 0.999 for raw 1..7, so the raw class is recoverable);
# -1 = unknown: raw 0 "invalid" when has_quality is true, no 0x60C frame when it is false.
float32 existence_probability

# Orientation [rad] of the object in the radar frame, CCW from x (Obj_OrientationAngle, wrapped
# to (-pi, pi]: the raw range reaches 229.2 deg), and its
# standard deviation [rad] (Obj_Orientation_rms); std -1 when unknown or invalid (rms raw 31).
float32 orientation
float32 orientation_std

# Relative acceleration [m/s^2] in the radar frame's axes (Obj_ArelLong, Obj_ArelLat).
geometry_msgs/Vector3 relative_acceleration

# Which optional frames were received for this object in this cycle.
bool has_quality
bool has_extended

# The paper's three radar messages.
RadarReturn radar_return
RadarObjectDimensions dimensions
RadarSensorRange sensor_range
