# One measurement cycle of a Continental ARS408-21 object list.
# header.stamp: time of the cycle's 0x60A Obj_0_Status frame (the measurement time).
# header.frame_id: the radar frame (REP-103: x forward, y left, z up), part of the vehicle's tf tree.
Header header

# Obj_MeasCounter of the cycle (wraps at 65536).
uint16 meas_counter
# Obj_NofObjects announced by the 0x60A frame.
uint16 announced_objects
# True when every expected frame arrived; false when the cycle was closed by the next 0x60A or a
# timeout with frames missing.
bool complete
# Cycles lost between the previous published cycle and this one (MeasCounter gap).
uint32 lost_cycles

RadarObject[] objects
