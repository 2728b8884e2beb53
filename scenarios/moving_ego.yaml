# A moving ego (issue 16): the ego drives along the right lane at 1.5 m/s for the whole scene while
# one pedestrian walks along the south pavement at 1.2 m/s in +X (next to the ego, overtaken by it)
# and another along the north pavement at 1.0 m/s in -X (towards it). Same street as
# single_pedestrian; nobody crosses the ego's path.
name: moving_ego
description: The ego drives at 1.5 m/s; pedestrians walk along both pavements.
duration_s: 16.0
seed: 6

ego:
  # base_link in map; yaw follows the path.
  motion: {type: waypoints, waypoints: [[-8.0, -1.75], [20.0, -1.75]], speed_mps: 1.5}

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
  - {id: 1, group: south_pavement, shape: {type: circle, radius_m: 0.25},
     motion: {type: waypoints, waypoints: [[-2.0, -5.0], [18.0, -5.0]], speed_mps: 1.2, start_delay_s: 0.5}}
  - {id: 2, group: north_pavement, shape: {type: circle, radius_m: 0.25},
     motion: {type: waypoints, waypoints: [[14.0, 5.0], [-4.0, 5.0]], speed_mps: 1.0, start_delay_s: 0.5}}
