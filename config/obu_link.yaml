# OBU side of the link (obu_link_node). Loaded into the node's private namespace by
# launch/obu_link.launch; station_id, rsu_address and keys are usually set per vehicle there.

station_id: 1               # this vehicle's ETSI StationID [1 .. 2^32-1]
rsu_address: 127.0.0.1      # RSU host (or "host:port")
rsu_port: 47000             # RSU UDP port
rsu_station_id: 1000        # accept RSU messages only from this station (0: any trusted)
bind_address: 0.0.0.0       # local UDP address (the RSU replies to it)
port: 0                     # local UDP port, 0 = ephemeral
private_key: ""             # PEM private key of station_id (v2x_keygen); "" sends unsigned
trust_store: ""             # directory of station_<id>.pub.pem files, or YAML map id -> PEM
require_signature: true     # reject unsigned datagrams
max_age_s: 2.0              # oldest accepted envelope timestamp [s]
max_future_s: 0.5           # how far a timestamp may lead this clock [s]
replay_window: 256          # anti-replay window [datagrams]
max_datagram_bytes: 65000   # largest datagram sent or accepted [bytes]; larger lists are segmented
diagnostics_period_s: 1.0   # /diagnostics period [s]
diagnostics_no_input_error_s: 5.0  # ERROR after this long without an accepted datagram from the RSU
                            # (it sends the signal state every cycle) [s]; 0 = never
