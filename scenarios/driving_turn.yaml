# Driving and turning (issue 17, false motion while driving): the ego drives at 3 m/s along a
# wide street, makes a U-turn (radius 3 m, 1 rad/s) round a traffic island and drives back, so
# kerbs, house fronts, a parked car and bollards are seen from ever new angles, while three
# pedestrians walk: two across the street at the two zebra crossings, one along the south edge
# of the road towards the ego. Everything lies inside the demo's fixed grid (x -6..26, y -8..8).
name: driving_turn
description: The ego drives at 3 m/s, makes a U-turn and drives back; three pedestrians walk.
duration_s: 16.0
seed: 8

ego:
  # base_link in map; yaw follows the path (the U-turn is 12 chords of 15 deg).
  motion:
    type: waypoints
    speed_mps: 3.0
    waypoints: [[-4.0, -2.0], [16.0, -2.0], [16.776, -1.898], [17.5, -1.598], [18.121, -1.121],
                [18.598, -0.5], [18.898, 0.224], [19.0, 1.0], [18.898, 1.776], [18.598, 2.5],
                [18.121, 3.121], [17.5, 3.598], [16.776, 3.898], [16.0, 4.0], [-4.0, 4.0]]

world:
  segments:
    # Kerbs at y = +-5.5 m, lowered (open) at the crossings x = -2..1 and x = 7..10.
    - {name: kerb_south_west, kind: kerb, points: [[-20.0, -5.5], [-2.0, -5.5]]}
    - {name: kerb_south_mid, kind: kerb, points: [[1.0, -5.5], [7.0, -5.5]]}
    - {name: kerb_south_east, kind: kerb, points: [[10.0, -5.5], [30.0, -5.5]]}
    - {name: kerb_north_west, kind: kerb, points: [[-20.0, 5.5], [-2.0, 5.5]]}
    - {name: kerb_north_mid, kind: kerb, points: [[1.0, 5.5], [7.0, 5.5]]}
    - {name: kerb_north_east, kind: kerb, points: [[10.0, 5.5], [30.0, 5.5]]}
    - {name: facade_south, kind: wall, points: [[-20.0, -7.5], [30.0, -7.5]]}
    - {name: facade_north, kind: wall, points: [[-20.0, 7.5], [30.0, 7.5]]}
    - {name: parked_car, kind: wall,
       points: [[-5.5, -5.3], [-1.0, -5.3], [-1.0, -3.6], [-5.5, -3.6], [-5.5, -5.3]]}
    - {name: traffic_island, kind: kerb,
       points: [[21.5, -1.0], [24.0, -1.0], [24.0, 3.0], [21.5, 3.0], [21.5, -1.0]]}
  poles:
    - {name: bollard_island, center: [21.2, 1.0], radius_m: 0.1}
    - {name: sign_crossing_south, center: [6.8, -6.0], radius_m: 0.04}
    - {name: sign_crossing_north, center: [10.2, 6.0], radius_m: 0.04}

pedestrians:
  - {id: 1, group: east_crossing, shape: {type: circle, radius_m: 0.25},
     motion: {type: waypoints, waypoints: [[8.5, -6.5], [8.5, 6.5]], speed_mps: 1.2, start_delay_s: 6.0}}
  - {id: 2, group: west_crossing, shape: {type: circle, radius_m: 0.25},
     motion: {type: waypoints, waypoints: [[-0.5, 6.5], [-0.5, -6.5]], speed_mps: 1.0, start_delay_s: 3.0}}
  - {id: 3, group: road_edge, shape: {type: circle, radius_m: 0.25},
     motion: {type: waypoints, waypoints: [[22.0, -4.8], [2.0, -4.8]], speed_mps: 1.0, start_delay_s: 0.5}}
