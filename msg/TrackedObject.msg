# One object tracked in the dynamic occupancy grid (OccupancyPredictionNodelet). Frame: the
# enclosing TrackedObjectArray's header.frame_id (the grid frame); time: its header.stamp.

# Track id, unique and stable for the lifetime of the track (never reused by the node).
uint32 id

# Life cycle.
uint8 state
uint8 STATE_TENTATIVE=0   # born, fewer than ~confirm_hits associated detections
uint8 STATE_CONFIRMED=1   # confirmed and associated in this update
uint8 STATE_COASTING=2    # confirmed, not seen in this update (position predicted)

# Time since the track was born [s], and number of associated detections.
float64 age_s
uint32 hits

# Estimated centre (Kalman filter) [m] in the grid frame, z = 0; covariance row-major
# [x, y] x [x, y] [m^2].
geometry_msgs/Point position
float64[4] position_covariance

# Estimated velocity over ground [m/s] in the grid frame, z = 0; covariance row-major
# [vx, vy] x [vx, vy] [m^2/s^2].
geometry_msgs/Vector3 velocity
float64[4] velocity_covariance

# Speed [m/s] and direction of motion [rad, counter-clockwise from the frame's x axis, in
# (-pi, pi]], with first-order standard deviations [m/s], [rad] (heading_std is inf at speed 0).
float64 speed
float64 speed_std
float64 heading
float64 heading_std

# True if the predictor moves this object (speed above ~min_speed_mps and
# ~standing_speed_sigmas standard deviations); false: predicted to stand still.
bool moving

# Footprint of the last associated detection: its cells' centres [m] in the grid frame
# (z = 0) and their dynamic occupancy probabilities [0..1], same order.
geometry_msgs/Point[] footprint_cells
float32[] footprint_probabilities
