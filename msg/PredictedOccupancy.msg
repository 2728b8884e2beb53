# Predicted occupancy of the grid at several horizons (OccupancyPredictionNodelet), the paper's
# prediction model: objects shifted by v t / resolution cells, spread growing with t, combined
# with the static layer as 1 - (1 - P_s)(1 - P_d).
# header.stamp: the time t = 0 of the prediction (the stamp of the dynamic_grid used).
# header.frame_id: the grid frame.
Header header

# Geometry of every layer (resolution [m/cell], width, height [cells], origin [m] = pose of
# cell (0, 0)'s lower-left corner in header.frame_id), as in nav_msgs/OccupancyGrid.
nav_msgs/MapMetaData info

# Prediction model.
uint8 mode
uint8 MODE_TRACKED=0       # estimated velocities and covariances (tracker)
uint8 MODE_PAPER_EXACT=1   # the paper's known speed and direction for every object

# Horizon of each layer [s] after header.stamp, ascending (0 = the current grid).
float32[] horizons_s

# One layer per horizon in the paper's Table 1 values (-1 unknown, 0 free, 20, 40, 70, 100),
# flattened: data[k * width * height + row * width + column] is the cell (column, row) of
# horizon k (row-major, row 0 at the origin, as nav_msgs/OccupancyGrid.data).
# Size: len(horizons_s) * width * height.
int8[] data
