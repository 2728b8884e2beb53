# The paper's Fig. 7 scene, long enough to score the 30 s horizon: the single_pedestrian street
# and pedestrian (0.1 m/s in +Y on the zebra crossing, ego vehicle waiting), 50 s instead of 30 s.
# A prediction made at t0 can be checked against the truth at t0 + 30 s for t0 <= 20 s (the
# tracker confirms the pedestrian within a few seconds). Used by tools/run-demo for Fig. 7 and the
# 30 s metrics (prediction_report), and by test/rostest/prediction_eval.test.
name: paper_prediction
description: The paper's Fig. 7 scene (one pedestrian at 0.1 m/s in +Y), 50 s.
duration_s: 50.0          # simulated time [s]
seed: 7                   # seeds the lidar noise and dropouts

ego:
  motion: {type: standing, pose: [0.0, -1.75, 0.0]}    # x [m], y [m], yaw [deg]: right lane

world:
  segments:
    - {name: kerb_south_west, kind: kerb, points: [[-20.0, -3.5], [7.0, -3.5]]}
    - {name: kerb_south_east, kind: kerb, points: [[10.0, -3.5], [30.0, -3.5]]}
    - {name: kerb_north_west, kind: kerb, points: [[-20.0, 3.5], [7.0, 3.5]]}
    - {name: kerb_north_east, kind: kerb, points: [[10.0, 3.5], [30.0, 3.5]]}
    - {name: facade_south, kind: wall, points: [[-20.0, -7.0], [30.0, -7.0]]}
    - {name: facade_north, kind: wall, points: [[-20.0, 7.0], [30.0, 7.0]]}
  poles:
    - {name: sign_south, center: [6.6, -3.8], radius_m: 0.04}
    - {name: sign_north, center: [10.4, 3.8], radius_m: 0.04}

pedestrians:
  - id: 1
    group: crossing
    shape: {type: circle, radius_m: 0.25}
    motion: {type: constant_velocity, start: [8.5, -1.5], velocity_mps: [0.0, 0.1]}
