# The paper's reference scene for the prediction: the ego vehicle (Pioneer 3DX with a SICK
# LMS1xx) waits in its lane before a zebra crossing; one pedestrian crosses at 0.1 m/s in +Y.
# Frames: map x along the road (the vehicle faces +x), map y to the vehicle's left.
name: single_pedestrian
description: One pedestrian crossing the zebra crossing at 0.1 m/s in +Y; ego vehicle waiting.
duration_s: 30.0          # simulated time [s]
seed: 1                   # seeds the lidar noise and dropouts

ego:
  motion: {type: standing, pose: [0.0, -1.75, 0.0]}    # x [m], y [m], yaw [deg]: right lane

world:
  segments:
    # Kerbs of the 7 m road, lowered (gap) at the zebra crossing x = 7..10 m.
    - {name: kerb_south_west, kind: kerb, points: [[-20.0, -3.5], [7.0, -3.5]]}
    - {name: kerb_south_east, kind: kerb, points: [[10.0, -3.5], [30.0, -3.5]]}
    - {name: kerb_north_west, kind: kerb, points: [[-20.0, 3.5], [7.0, 3.5]]}
    - {name: kerb_north_east, kind: kerb, points: [[10.0, 3.5], [30.0, 3.5]]}
    # House fronts behind the 3.5 m pavements.
    - {name: facade_south, kind: wall, points: [[-20.0, -7.0], [30.0, -7.0]]}
    - {name: facade_north, kind: wall, points: [[-20.0, 7.0], [30.0, 7.0]]}
  poles:
    # Zebra-crossing sign posts.
    - {name: sign_south, center: [6.6, -3.8], radius_m: 0.04}
    - {name: sign_north, center: [10.4, 3.8], radius_m: 0.04}

pedestrians:
  - id: 1
    group: crossing
    shape: {type: circle, radius_m: 0.25}
    motion: {type: constant_velocity, start: [8.5, -1.5], velocity_mps: [0.0, 0.1]}
