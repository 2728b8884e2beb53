# The paper's evaluation scene: a group of pedestrians stands on the zebra crossing while
# another group walks across it; the ego vehicle waits. Same street as single_pedestrian.
name: mixed
description: Standing group on the crossing plus a walking group crossing in -Y; ego waiting.
duration_s: 20.0
seed: 2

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
    # A garden fence with a corner on the north pavement.
    - {name: fence_north, kind: fence, points: [[12.0, 7.0], [12.0, 5.5], [18.0, 5.5], [18.0, 7.0]]}
  poles:
    - {name: sign_south, center: [6.6, -3.8], radius_m: 0.04}
    - {name: sign_north, center: [10.4, 3.8], radius_m: 0.04}
    - {name: bollard_south, center: [10.4, -3.8], radius_m: 0.10}

pedestrians:
  # Standing group, chatting on the crossing (west half of it).
  - {id: 1, group: standing, shape: {type: circle, radius_m: 0.25},
     motion: {type: standing, position: [7.6, 0.4]}}
  - {id: 2, group: standing, shape: {type: circle, radius_m: 0.22},
     motion: {type: standing, position: [7.9, 1.1]}}
  - {id: 3, group: standing, shape: {type: circle, radius_m: 0.28},
     motion: {type: standing, position: [7.4, 1.8]}}
  # Shoulders across the heading: semi-axis x (along the body) 0.15 m, y 0.25 m.
  - {id: 4, group: standing, shape: {type: ellipse, semi_axes_m: [0.15, 0.25], yaw_deg: 90.0,
                                     follow_heading: false},
     motion: {type: standing, position: [8.2, 0.2]}}
  # Walking group crossing from the north pavement to the south one (east half of the crossing).
  - {id: 10, group: walking, shape: {type: circle, radius_m: 0.25},
     motion: {type: waypoints, waypoints: [[9.2, 5.0], [9.2, -5.0]], speed_mps: 1.2}}
  - {id: 11, group: walking, shape: {type: circle, radius_m: 0.23},
     motion: {type: waypoints, waypoints: [[9.7, 5.6], [9.6, -4.6]], speed_mps: 1.2}}
  - {id: 12, group: walking, shape: {type: ellipse, semi_axes_m: [0.15, 0.25]},
     motion: {type: waypoints, waypoints: [[9.4, 6.3], [9.4, -5.0], [12.0, -5.2]],
              speed_mps: 1.3, start_delay_s: 1.0}}
  # A hesitant pedestrian: walks 2 s, stops 1.5 s, repeats.
  - {id: 13, group: walking, shape: {type: circle, radius_m: 0.25},
     motion: {type: stop_and_go, waypoints: [[8.8, -5.0], [8.8, 5.0]], speed_mps: 1.0,
              walk_s: 2.0, stop_s: 1.5, start_delay_s: 2.0}}
  # Someone waiting on the south pavement, seen through the lowered kerb.
  - {id: 20, group: waiting, shape: {type: circle, radius_m: 0.25},
     motion: {type: standing, position: [8.0, -4.4]}}
