"""Dynamic vision sensor (event camera) emulation from camera frames; no ROS in here.

* :mod:`.event_model` -- per-pixel log-intensity change detector (ON/OFF events).
* :mod:`.accumulator` -- events -> event image over a time window or with exponential decay.
* :mod:`.carla_events` -- Carla's DVS event layout (raw buffer, ROS bridge PointCloud2).
* :mod:`.report` -- the vtest.avi measurement: event density on moving vs still people.
"""
