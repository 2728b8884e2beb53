# State of the pedestrian crossing's traffic signal, decided by the RSU's traffic optimizer.
# header.stamp: decision time; header.frame_id: the global frame of the crossing (e.g. "map").
Header header

# Current phase.
uint8 phase
# Vehicles may go, pedestrians wait.
uint8 PHASE_VEHICLE_GREEN=0
# Vehicles stop if they safely can.
uint8 PHASE_VEHICLE_YELLOW=1
# Vehicles red, pedestrians may cross (held while pedestrians are on or about to enter).
uint8 PHASE_PEDESTRIAN_WALK=2
# Vehicles red, pedestrians must not start crossing.
uint8 PHASE_PEDESTRIAN_CLEARANCE=3

# Earliest time until the current phase may end, given the current demand [s].
float32 remaining
# Latest time until the current phase ends [s]; -1 = open-ended (vehicle green, no demand).
float32 max_remaining
# Earliest time until vehicles get red [s]; 0 = red now.
float32 vehicle_red_in
# Earliest time until vehicles get green [s]; 0 = green now.
float32 vehicle_green_in
# Time since the current phase started [s].
float32 elapsed

# Fused pedestrians inside the crossing polygon, and predicted to enter it within the lookahead.
uint32 pedestrians_on_crossing
uint32 pedestrians_approaching

# Why the optimizer is in / changed to this phase (human readable).
string reason
