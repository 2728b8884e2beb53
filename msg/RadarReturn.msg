# Position and velocity of one radar object's reflection centre: the paper's "radar return"
# message (doppler velocity and position, float64). Frame: the enclosing RadarObjectArray's
# header.frame_id, the radar frame (REP-103: x forward = Obj_DistLong, y left = Obj_DistLat,
# z up; origin at the sensor).

# Position [m] in the radar frame (z = 0: the ARS408-21 measures no elevation).
geometry_msgs/Point position

# Doppler velocity [m/s]: the relative velocity projected on the line of sight from the sensor
# to the object; negative = approaching, positive = receding.
float64 doppler_velocity

# Relative velocity [m/s] in the radar frame's axes (Obj_VrelLong, Obj_VrelLat) as the radar
# measures it: the rate of change of `position` in the moving radar frame.
geometry_msgs/Vector3 relative_velocity

# Velocity over ground [m/s], expressed in the radar frame's axes: relative_velocity compensated
# for the ego motion (vehicle speed, yaw rate incl. omega x r for the mount offset and the object's
# lever arm). Only meaningful when velocity_compensated is true (ego odometry and the radar's tf
# were available).
geometry_msgs/Vector3 ground_velocity
bool velocity_compensated

# Position covariance [m^2], 3x3 row-major in the radar frame: [0] = Obj_DistLong_rms^2 (x),
# [4] = Obj_DistLat_rms^2 (y), [8] = 0. A diagonal element [0] (x) or [4] (y) is -1 (its row
# and column 0) when that rms is unknown: no 0x60C quality frame (both) or rms raw 31 "invalid".
float64[9] position_covariance

# Relative-velocity covariance [(m/s)^2], 3x3 row-major in the radar frame: [0] =
# Obj_VrelLong_rms^2, [4] = Obj_VrelLat_rms^2. [0] / [4] = -1 when unknown, as above.
float64[9] velocity_covariance

# Radar cross section [dBm^2] (Obj_RCS).
float64 rcs
