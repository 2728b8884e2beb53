# Navigation advisory from the RSU to one vehicle.
# header.stamp: decision time; header.frame_id: the receiving vehicle's local frame
# (e.g. "base_link": x along the vehicle heading, y to the left), which stop_point uses.
Header header

# The vehicle this advisory is for (ETSI StationID of its OBU).
uint32 station_id

# What the vehicle should do.
uint8 action
# Nothing ahead requires a change.
uint8 ACTION_PROCEED=0
# Slow down to target_speed.
uint8 ACTION_SLOW_DOWN=1
# Stop before the stop line (at stop_point).
uint8 ACTION_STOP=2

# Advised speed [m/s]: the lower speed for SLOW_DOWN, 0 for STOP, the current speed for PROCEED.
float32 target_speed

# Distance along the heading to the stop line [m]; -1 if no crossing is ahead.
float32 distance_to_stop_line

# Time to reach the crossing at the current speed [s]; -1 if standing or no crossing ahead.
float32 time_to_arrival

# The stop line on the vehicle's path, in header.frame_id [m].
geometry_msgs/Point stop_point

# Why (human readable), e.g. "pedestrian predicted on the crossing at arrival in 3.2 s; ...".
string reason
