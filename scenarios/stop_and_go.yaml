# Stop-and-go (issue 16): a pedestrian crosses at 1.2 m/s in +Y but stops for 2 s after every 2.5 s
# of walking (checking the traffic); another walks along the north pavement at 1.0 m/s in -X. The
# ego waits before the crossing. Same street as single_pedestrian.
name: stop_and_go
description: A stop-and-go pedestrian crossing (2.5 s walking, 2 s standing) and a pavement walker; ego waiting.
duration_s: 20.0
seed: 5

ego:
  motion: {type: standing, pose: [0.0, -1.75, 0.0]}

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
    - {name: sign_south, center: [6.6, -3.8], radius_m: 0.04}
    - {name: sign_north, center: [10.4, 3.8], radius_m: 0.04}

pedestrians:
  - {id: 1, group: stop_and_go, shape: {type: circle, radius_m: 0.25},
     motion: {type: stop_and_go, waypoints: [[8.5, -5.0], [8.5, 5.5]], speed_mps: 1.2,
              walk_s: 2.5, stop_s: 2.0, start_delay_s: 1.0}}
  - {id: 2, group: pavement, shape: {type: circle, radius_m: 0.25},
     motion: {type: waypoints, waypoints: [[16.0, 5.2], [-2.0, 5.2]], speed_mps: 1.0, start_delay_s: 0.5}}
