# Occlusion test scene: pedestrian 2 walks in +Y behind pedestrian 1, who stands between it
# and the lidar; for about a second pedestrian 2 is (partly) hidden.
name: occlusion
description: One pedestrian passes behind another standing one, as seen from the waiting ego.
duration_s: 10.0
seed: 3

ego:
  motion: {type: standing, pose: [0.0, -1.75, 0.0]}

world:
  segments:
    - {name: kerb_south_west, kind: kerb, points: [[-20.0, -3.5], [7.0, -3.5]]}
    - {name: kerb_south_east, kind: kerb, points: [[10.0, -3.5], [30.0, -3.5]]}
    - {name: kerb_north_west, kind: kerb, points: [[-20.0, 3.5], [7.0, 3.5]]}
    - {name: kerb_north_east, kind: kerb, points: [[10.0, 3.5], [30.0, 3.5]]}
    - {name: facade_south, kind: wall, points: [[-20.0, -7.0], [30.0, -7.0]]}
    - {name: facade_north, kind: wall, points: [[-20.0, 7.0], [30.0, 7.0]]}

pedestrians:
  # Near, standing on the line of sight from the laser (x = 0.16, y = -1.75) to the walker at t = 5 s.
  - {id: 1, group: occluder, shape: {type: circle, radius_m: 0.3},
     motion: {type: standing, position: [4.5, -1.75]}}
  # Far, crossing behind pedestrian 1: y = -1.75 at t = 5 s.
  - {id: 2, group: occluded, shape: {type: circle, radius_m: 0.25},
     motion: {type: constant_velocity, start: [9.0, -6.75], velocity_mps: [0.0, 1.0]}}
