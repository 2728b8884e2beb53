# The local costmap: a window about the robot on the grids of costmap_common.yaml.
local_costmap:
  global_frame: odom
  rolling_window: true
  width: 8.0                     # m
  height: 8.0                    # m
  resolution: 0.05               # m, the grids' resolution
  update_frequency: 10.0         # Hz
  publish_frequency: 2.0         # Hz
  plugins:
    - {name: occupancy, type: "costmap_2d::StaticLayer"}
    - {name: prediction, type: "costmap_2d::StaticLayer"}
    - {name: inflation, type: "costmap_2d::InflationLayer"}
