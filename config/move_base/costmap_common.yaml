# move_base / costmap_2d on this package's grids (pioneer3dx.launch move_base:=true; move_base and
# costmap_2d are not packaged in Debian: install them from ROS Noetic). Loaded into both costmaps.
# The Table 1 bands must not be flattened to free: a StaticLayer with trinary_costmap false scales
# every value below lethal_cost_threshold to cost = value / 100 x 252, so
#   -1 -> NO_INFORMATION (255), 0 -> 0, 20 -> 50, 40 -> 100, 70 -> 176, 100 -> LETHAL (254).
footprint: [[0.255, 0.19], [0.255, -0.19], [-0.30, -0.19], [-0.30, 0.19]]   # Pioneer 3DX [m], base_link
robot_base_frame: base_link
transform_tolerance: 0.3
# the probabilistic occupancy now: the DynamicGridNodelet's prob_grid (P_O = P_O,s + P_O,d)
occupancy:
  map_topic: prob_grid
  subscribe_to_updates: true     # prob_grid_updates when the grid runs with full_grid_period_s > 0
  trinary_costmap: false         # keep the bands 20 / 40 / 70 (a trinary map makes them free)
  lethal_cost_threshold: 100     # only band 100 is an obstacle
  track_unknown_space: true
  unknown_cost_value: -1
  use_maximum: false             # the first layer: its costs are written as they are
  first_map_only: false          # every new grid replaces the last
# the time-aware layer: the predicted occupancy at the prediction's display_horizon_s (5 s by
# default), so the planner avoids where pedestrians will be; added by maximum over the layer above
prediction:
  map_topic: predicted_grid
  subscribe_to_updates: true
  trinary_costmap: false
  lethal_cost_threshold: 100
  track_unknown_space: false     # unknown in the prediction adds nothing
  use_maximum: true
  first_map_only: false
inflation:
  inflation_radius: 0.45         # m
  cost_scaling_factor: 5.0
