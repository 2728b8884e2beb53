# Roadside unit (rsu_node) parameters. Loaded into the node's private namespace by
# launch/rsu.launch. Frames: "map" is the shared global frame of all OBU lists.

station_id: 1000            # this RSU's ETSI StationID (envelope sender id) [1 .. 2^32-1]
bind_address: 0.0.0.0       # UDP address to listen on (127.0.0.1 for loopback only)
port: 47000                 # UDP port OBUs send to
private_key: ""             # PEM private key of station_id (v2x_keygen); "" sends unsigned
trust_store: ""             # directory of station_<id>.pub.pem files, or YAML map id -> PEM
require_signature: true     # reject unsigned datagrams (switch off only for debugging)
max_age_s: 2.0              # oldest accepted envelope timestamp (receiver clock) [s]
max_future_s: 0.5           # how far an envelope timestamp may lead the receiver clock [s]
replay_window: 256          # per-station anti-replay window (reordering tolerated) [datagrams]
max_datagram_bytes: 65000   # largest datagram sent or accepted [bytes] (UDP max 65507)
diagnostics_period_s: 1.0   # /diagnostics publishing period [s]

cycle_hz: 10.0              # fusion + filter + send cycle rate [Hz]: at least this often
cycle_on_arrival: true      # also run a cycle as soon as an OBU list arrives (lowest latency); false =
                            # strictly every 1 / cycle_hz (the load figures of the README)
min_cycle_interval_s: 0.02  # on arrival, not sooner than this (nor than twice the last cycle's duration)
                            # after the last cycle started [s]; <= 1 / cycle_hz
expiry_s: 1.0               # an OBU silent this long has its objects dropped [s]
frame_id: map               # frame of the OBU lists and of rsu/fused_objects
vehicle_frame_id: base_link # frame_id of the lists/advisories sent to vehicles (their local frame)
include_ego_objects: true   # fuse each OBU's own ego state as a VEHICLE object ("<id>:ego")
exclude_self: true          # do not send a vehicle the fused object that is itself
send_signal_state: true     # also send the signal state to every OBU
advisory_refresh_s: 1.0     # an unchanged PROCEED advisory is repeated this often [s] (SLOW_DOWN and
                            # STOP go out every cycle); 0 = every advisory every cycle

fusion:
  gate_probability: 0.9999  # chi-square gate (2 dof) of the Mahalanobis association test: at 0.99 one
                            # pedestrian seen by two cars splits in about 1 of 700 cycles (duplicates)
  ci_criterion: trace       # Covariance Intersection omega minimises 'trace' or 'det' of P
  max_gate_distance_m: 10.0 # cap of the KD-tree pre-gate radius [m]
  cov_floor: 0.0001         # smallest covariance eigenvalue accepted from senders [m^2]
  max_prediction_s: 2.0     # objects are never extrapolated further than this [s]

range:                      # detection range per vehicle: sector about its heading
  default:
    radius_m: 50.0          # range [m]
    fov_deg: 360.0          # full opening angle centred on the heading [deg]; 360 = all round
  vehicles: {}              # per station id, e.g. {"2": {radius_m: 80.0, fov_deg: 120.0}}

obu_addresses: {}           # static "host:port" per station id; default: the source address
                            # of the station's last authenticated datagram

# Zebra crossing polygon, global frame, (x, y) vertices [m].
crossing_polygon: [[-2.0, -4.0], [2.0, -4.0], [2.0, 4.0], [-2.0, 4.0]]

signal:                     # traffic optimizer timing [s]
  veh_min_green_s: 6.0      # vehicle green served at least this long
  yellow_s: 3.0             # vehicle yellow
  ped_min_green_s: 5.0      # pedestrian walk at least this long
  ped_max_green_s: 30.0     # walk never held longer than this
  clearance_s: 2.0          # clearance after walk (vehicles still red)
  max_clearance_s: 10.0     # clearance extended while pedestrians are on the crossing, up to this
  lookahead_s: 3.0          # "about to enter": predicted inside the crossing within this [s]
  lookahead_step_s: 0.25    # prediction sampling [s]
  max_pedestrian_speed_mps: 4.0  # faster "pedestrians" do not create demand [m/s]

recommender:                # navigation advisories
  stop_line_offset_m: 2.0   # stop line before the crossing's entry edge [m]
  vehicle_length_m: 4.5     # vehicle length added to the crossing exit [m]
  corridor_half_width_m: 2.5  # lateral half width of the vehicle's path [m]
  time_margin_s: 1.0        # widens the vehicle's occupancy window on both sides [s]
  horizon_s: 10.0           # pedestrian prediction horizon [s]
  step_s: 0.1               # prediction sampling [s]
  min_advisory_speed_mps: 2.0   # below this a SLOW_DOWN becomes a STOP [m/s]
  comfortable_decel_mps2: 2.5   # yellow dilemma zone: cannot stop -> proceed [m/s^2]
  standstill_speed_mps: 0.3     # slower counts as standing [m/s]
