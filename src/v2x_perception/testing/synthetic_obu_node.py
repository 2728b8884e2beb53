"""rospy stand-in for a vehicle's OBU perception: publishes :mod:`v2x_perception.demo.world`'s object list
of one vehicle on ``obu/object_list`` at ``~rate_hz``.

Parameters: ``~vehicle_index`` (int, 0..2), ``~station_id`` (int), ``~rate_hz`` (float, 10),
``~t0`` (float, wall-clock epoch seconds of world time 0; default: node start),
``~pedestrian_delay_s`` (float, 1e9: the pedestrian waits at the kerb),
``~vehicle1_speed_mps`` (float, 0: vehicle 1 approaches the crossing at this speed).
"""

import math

import rospy

from v2x_perception.demo.world import DemoWorld, Mover
from v2x_perception.v2x import conversions


def main():
    rospy.init_node('synthetic_obu')
    index = int(rospy.get_param('~vehicle_index', 0))
    station_id = int(rospy.get_param('~station_id', index + 1))
    rate = float(rospy.get_param('~rate_hz', 10.0))
    t0 = float(rospy.get_param('~t0', 0.0)) or rospy.get_time()
    world = DemoWorld()
    world.pedestrian = Mover((0.0, -5.0), velocity=(0.0, 1.2),
                             delay_s=float(rospy.get_param('~pedestrian_delay_s', 1e9)),
                             loop_s=float(rospy.get_param('~pedestrian_loop_s', 0.0)))
    speed = float(rospy.get_param('~vehicle1_speed_mps', 0.0))
    if speed:
        world.vehicles[0] = Mover((-45.0, -2.0), velocity=(speed, 0.0), heading=0.0,
                                  loop_s=float(rospy.get_param('~vehicle1_loop_s', 0.0)))
    pub = rospy.Publisher('obu/object_list', _list_class(), queue_size=2)
    rospy.loginfo('synthetic_obu: vehicle %d as station %d at %.1f Hz', index + 1, station_id,
                  rate)
    r = rospy.Rate(rate)
    while not rospy.is_shutdown():
        now = rospy.Time.now()
        olist = world.object_list(index, station_id, now.to_sec() - t0, now.to_sec())
        msg = conversions.object_list_to_msg(olist)
        msg.header.stamp = now
        pub.publish(msg)
        try:
            r.sleep()
        except rospy.ROSInterruptException:
            break


def _list_class():
    from v2x_perception.msg import V2XObjectList

    return V2XObjectList


if __name__ == '__main__':
    main()
