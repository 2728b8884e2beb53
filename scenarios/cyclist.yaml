# Tracking what moves fast (issue 16): a cyclist rides along the far lane at 4 m/s past the waiting
# ego vehicle, an e-scooter follows at 6 m/s, a pedestrian crosses at 1.4 m/s. Same street as
# single_pedestrian.
name: cyclist
description: A cyclist at 4 m/s and an e-scooter at 6 m/s along the far lane, a pedestrian crossing; ego waiting.
duration_s: 12.0
seed: 3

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
    # Zebra-crossing sign posts.
    - {name: sign_south, center: [6.6, -3.8], radius_m: 0.04}
    - {name: sign_north, center: [10.4, 3.8], radius_m: 0.04}

pedestrians:
  # A bicycle and its rider seen from above: 1.8 m x 0.6 m, along the heading.
  - {id: 30, group: cyclist, shape: {type: ellipse, semi_axes_m: [0.9, 0.3]},
     motion: {type: waypoints, waypoints: [[-2.0, 1.5], [19.0, 1.5]], speed_mps: 4.0, start_delay_s: 1.0}}
  - {id: 31, group: scooter, shape: {type: ellipse, semi_axes_m: [0.6, 0.3]},
     motion: {type: waypoints, waypoints: [[-4.0, 2.2], [19.0, 2.2]], speed_mps: 6.0, start_delay_s: 5.0}}
  - {id: 1, group: crossing, shape: {type: circle, radius_m: 0.25},
     motion: {type: waypoints, waypoints: [[8.5, -5.0], [8.5, 5.0]], speed_mps: 1.4, start_delay_s: 0.5}}
