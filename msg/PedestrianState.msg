# Ground-truth state of one simulated pedestrian, as published by scenario_node inside a
# GroundTruth message. Frame: the enclosing GroundTruth's header.frame_id (the map frame);
# time: its header.stamp (the stamp of the scan simulated at the same instant).

# Pedestrian id from the scenario file; unique and stable within a scenario.
uint32 id

# Free-text group label from the scenario file (e.g. "standing", "walking"); may be empty.
string group

# Centre of the footprint [m] in the map frame; z = 0 (ground plane).
geometry_msgs/Point position

# Velocity over ground [m/s] in the map frame; z = 0. Zero while standing.
geometry_msgs/Vector3 velocity

# True while the pedestrian walks (speed > 0), false while standing (also during the stops of a
# stop-and-go pedestrian and after reaching the last waypoint).
bool moving

# Footprint shape. Circles also fill the ellipse fields (semi_axis_x = semi_axis_y = radius,
# yaw = 0), so a consumer can always treat the footprint as an ellipse.
uint8 shape
uint8 SHAPE_CIRCLE=0
uint8 SHAPE_ELLIPSE=1

# Circle radius [m]; for an ellipse the radius of its bounding circle (max semi-axis).
float64 radius

# Ellipse semi-axes [m] along the ellipse's own x and y axes.
float64 semi_axis_x
float64 semi_axis_y

# Orientation of the ellipse's x axis [rad] in the map frame, counter-clockwise from map x,
# in [-pi, pi); 0 for circles.
float64 yaw
