# The cooperative scene of issue 15 (the paper's title: a V2X-based perception). Vehicle A
# waits in the right lane before the zebra crossing; a van parked at the south kerb hides the
# crossing's south half from it. A pedestrian steps out of a house door on the south side and
# crosses: vehicle B, waiting in the other lane beyond the crossing, sees it at once, A only when
# it steps out from behind the van onto A's lane. The ego here is A; v2x_cooperative_demo runs
# the same scene for B with scenario_node's ~ego_pose (B_POSE below).
# Frames: map x along the road (A faces +x), map y to A's left.
name: v2x_crossing
description: A pedestrian hidden from vehicle A by a parked van, seen by vehicle B, crosses.
duration_s: 14.0          # simulated time [s]
seed: 5                   # seeds the lidar noise and dropouts

ego:
  motion: {type: standing, pose: [-2.0, -1.2, 0.0]}    # vehicle A; B: [12.0, 1.5, 180.0]

world:
  segments:
    # Kerbs of the 7 m road, lowered (gap) at the zebra crossing x = 7..10 m.
    - {name: kerb_south_west, kind: kerb, points: [[-20.0, -3.5], [7.0, -3.5]]}
    - {name: kerb_south_east, kind: kerb, points: [[10.0, -3.5], [30.0, -3.5]]}
    - {name: kerb_north_west, kind: kerb, points: [[-20.0, 3.5], [7.0, 3.5]]}
    - {name: kerb_north_east, kind: kerb, points: [[10.0, 3.5], [30.0, 3.5]]}
    # House fronts behind the 3.5 m pavements; on the south side a door at x = 7.9..9.1 opens
    # on a hall that runs east behind the facade (nobody outside sees into it).
    - {name: facade_south_west, kind: wall, points: [[-20.0, -7.0], [7.9, -7.0]]}
    - {name: hall_south, kind: wall, points: [[7.9, -7.0], [7.9, -9.0], [12.0, -9.0], [12.0, -7.0]]}
    - {name: facade_south_east, kind: wall, points: [[9.1, -7.0], [30.0, -7.0]]}
    - {name: facade_north, kind: wall, points: [[-20.0, 7.0], [30.0, 7.0]]}
    # The parked van (4.5 m x 1.7 m) at the south kerb, 1.5 m before the crossing.
    - {name: van, kind: wall, points: [[1.0, -1.75], [5.5, -1.75], [5.5, -3.45], [1.0, -3.45], [1.0, -1.75]]}

pedestrians:
  # In the hall at t = 0 (hidden from both), through the door at x = 8.5 at t = 2 s, into B's
  # view, on the crossing (y = -3.5) at t = 6.5 s, in A's view only once out of the van's shadow.
  - id: 1
    group: crossing
    shape: {type: circle, radius_m: 0.25}
    motion: {type: waypoints, waypoints: [[10.5, -8.0], [8.5, -8.0], [8.5, 6.0]], speed_mps: 1.0}
