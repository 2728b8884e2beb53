# The OBU <-> RSU link over an MQTT broker (README "The link over an MQTT broker"). Loaded by
# launch/rsu.launch and launch/obu_link.launch into the node's private namespace; used only with
# transport: mqtt (the launch files' transport argument). The envelopes stay signed end to end:
# the broker is not trusted.

broker_host: 127.0.0.1      # the broker (mosquitto)
broker_port: 1883           # its MQTT port (8883 is customary with TLS)
broker_username: ""         # "" = anonymous
broker_password_file: ""    # a file holding the password ("" = none)
broker_tls_ca_file: ""      # CA certificate of the broker: TLS on when set
broker_tls_cert_file: ""    # client certificate (mutual TLS), with broker_tls_key_file
broker_tls_key_file: ""
broker_keepalive_s: 10      # MQTT keepalive [s]: a dead broker is noticed within 1.5x this
topic_prefix: v2x           # topics <prefix>/<area>/up/<station> and <prefix>/<area>/down/<station>
areas: [default]            # RSU: the areas (tiles) it owns; vehicle: its areas until tiles say otherwise
tile_size_m: 0.0            # > 0: areas are square tiles of this size in the global frame [m]
tile_origin_m: [0.0, 0.0]   # corner of tile x0y0 in the global frame [m]
share_radius_m: 100.0       # a vehicle sends its list to every tile within this distance [m]
                            # (at least its detection range + the RSUs' range/default/radius_m)
