# The object list a station (vehicle OBU or roadside RSU) sends.
# header.frame_id: the frame of every position in this list (the shared global frame, e.g. "map",
# in OBU -> RSU lists; the receiving vehicle's local frame, e.g. "base_link", in RSU -> OBU lists).
# header.stamp: the reference time of the list (CPM referenceTime).
Header header

# Sending station (ETSI StationID).
uint32 station_id

# Station type (ETSI StationType).
uint8 station_type
uint8 STATION_UNKNOWN=0
uint8 STATION_PASSENGER_CAR=5
uint8 STATION_ROADSIDE_UNIT=15

# Ego state of the sending vehicle in header.frame_id (identity for an RSU): pose [m, rad] and
# velocity over ground [m/s], with covariances (6x6 row-major, as in V2XObject).
geometry_msgs/PoseWithCovariance ego_pose
geometry_msgs/TwistWithCovariance ego_velocity

V2XObject[] objects
