# The global costmap: the grid's whole extent (no rolling window), the occupancy layer only (the
# prediction's horizon matters for the local plan, not for the route).
global_costmap:
  global_frame: odom
  rolling_window: false
  update_frequency: 2.0          # Hz
  publish_frequency: 0.5         # Hz
  plugins:
    - {name: occupancy, type: "costmap_2d::StaticLayer"}
    - {name: inflation, type: "costmap_2d::InflationLayer"}
