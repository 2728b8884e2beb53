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
# [vx, vy] x [vx, vy] [m^2/s^2]. The velocity the prediction uses: the track's steady velocity (a
# line through its detections of the last seconds) where the filter agrees with it, else the
# Kalman filter's.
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

# Footprint the prediction starts from (lidar: the last associated detection; V2X only: the
# class-size footprint about the reported position): its cells' centres [m] in the grid frame
# (z = 0) and their dynamic occupancy probabilities [0..1], same order.
geometry_msgs/Point[] footprint_cells
float32[] footprint_probabilities
# Where the state comes from (bit mask): the ego's own lidar (a cluster of the dynamic grid),
# V2X (an object of the RSU's list, rsu/objects), or both (a V2X object associated with a lidar
# track: the lidar's footprint, the state fused by covariance intersection).
uint8 source
uint8 SOURCE_LIDAR=1
uint8 SOURCE_V2X=2
# The V2X objects fused into this track, as "station_id:object_id" (the V2XObject's source_ids,
# or "<sending station>:<object_id>" where it has none); empty for a lidar-only track.
string[] v2x_source_ids
# Object class (V2XObject's CLASS_* values): the V2X object's, CLASS_UNKNOWN (0) for lidar only.
uint8 classification
# Footprint size [m] used for the prediction: x = length along `yaw`, y = width, z = 0; the V2X
# object's dimensions (or its class prior), 0 for lidar-only tracks (the footprint cells say it).
geometry_msgs/Vector3 dimensions
# Orientation of the footprint [rad, ccw from the frame's x axis] (V2X objects; 0 for lidar only).
float64 yaw
