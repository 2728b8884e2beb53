# The ego vehicle drives towards the crossing at 2 m/s, stops 4.5 m before it and waits while
# a pedestrian crosses; a second pedestrian waits on the south pavement.
name: vehicle_approach
description: Ego vehicle approaches the zebra crossing and stops; one pedestrian crosses in +Y.
duration_s: 16.0
seed: 4

ego:
  # base_link in map; yaw follows the path. Stops at the last waypoint.
  motion: {type: waypoints, waypoints: [[-14.0, -1.75], [2.5, -1.75]], speed_mps: 2.0}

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
  - {id: 1, group: crossing, shape: {type: circle, radius_m: 0.25},
     motion: {type: waypoints, waypoints: [[8.5, -5.0], [8.5, 5.0]], speed_mps: 1.2,
              start_delay_s: 6.0}}
  - {id: 2, group: waiting, shape: {type: circle, radius_m: 0.25},
     motion: {type: standing, position: [7.8, -4.6]}}
