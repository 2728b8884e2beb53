# Where a radar object is as seen from the sensor, in polar form: the paper's "sensor range"
# message (float32). Frame: the radar frame (REP-103), origin at the sensor.

# Range [m]: distance from the sensor origin to the object, sqrt(DistLong^2 + DistLat^2).
float32 range
# Azimuth [rad]: angle from the radar's x axis, counter-clockwise (positive = to the left).
float32 azimuth
