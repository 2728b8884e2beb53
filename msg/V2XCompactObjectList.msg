# The payload of object lists on the OBU<->RSU link (envelope msg_type 1 and 2): the content of
# a V2XObjectList in a fifth of the bytes (146 bytes per object instead of 730 plus the source id
# strings), so a list of 200 objects fits one UDP datagram, one signature and one verification.
# obu_link_node converts to and from V2XObjectList; ROS topics carry V2XObjectList.
# header.frame_id: the frame of every position (global, e.g. "map", OBU -> RSU; the receiving
# vehicle's local frame, e.g. "base_link", RSU -> OBU). header.stamp: the list's reference time.
Header header

# Sending station (ETSI StationID) and V2XObjectList.STATION_* type.
uint32 station_id
uint8 station_type

# Ego state of the sending vehicle in header.frame_id (zero for an RSU): position [m], yaw
# [rad], planar position covariance (xx, xy, yy) [m^2], velocity over ground [m/s].
float64 ego_x
float64 ego_y
float64 ego_yaw
float64[3] ego_position_covariance
float64 ego_vx
float64 ego_vy

V2XCompactObject[] objects

# The ids the objects were fused from (RSU output; V2XObject.source_ids "station:object"), as
# parallel arrays: object i owns the source_count[i] entries after those of objects 0..i-1.
# source_object_ids 4294967295 is the station's own ego state ("station:ego").
uint32[] source_station_ids
uint32[] source_object_ids
