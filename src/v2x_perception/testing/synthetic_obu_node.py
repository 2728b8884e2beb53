"""rospy stand-in for a vehicle's OBU perception: publishes :mod:`v2x_perception.demo.world`'s object list
of one vehicle on ``obu/object_list`` at ``~rate_hz``.

Parameters: ``~vehicle_index`` (int, 0..2), ``~station_id`` (int, vehicle_index + 1), ``~rate_hz`` (float, 10),
``~t0`` (float, wall-clock epoch seconds of world time 0; default: node start),
``~pedestrian_delay_s`` (float, 1e9: the pedestrian waits at the kerb),
``~pedestrian_loop_s`` (float, 0: no loop), ``~vehicle1_speed_mps`` (float, 0: vehicle 1
approaches the crossing at this speed), ``~vehicle1_loop_s`` (float, 0: no loop).
"""

import dataclasses
from typing import Optional

import rospy

from v2x_perception.demo.world import DemoWorld, Mover
from v2x_perception.node_runner import config_from_params, start_node
from v2x_perception.v2x import conversions


@dataclasses.dataclass
class SyntheticObuConfig:
    """The node's private parameters (field = parameter name); ``station_id`` None =
    ``vehicle_index`` + 1, ``t0`` 0 = the node's start."""

    vehicle_index: int = 0
    station_id: Optional[int] = None
    rate_hz: float = 10.0
    t0: float = 0.0
    pedestrian_delay_s: float = 1e9
    pedestrian_loop_s: float = 0.0
    vehicle1_speed_mps: float = 0.0
    vehicle1_loop_s: float = 0.0

    def __post_init__(self):
        vehicles = len(DemoWorld().vehicles)
        if not 0 <= self.vehicle_index < vehicles:
            raise ValueError("~vehicle_index must be in 0..%d, got %r"
                             % (vehicles - 1, self.vehicle_index))
        if self.station_id is None:
            self.station_id = self.vehicle_index + 1
        if not self.rate_hz > 0.0:
            raise ValueError("~rate_hz must be > 0, got %r" % self.rate_hz)


class SyntheticObu:
    def __init__(self):
        self.cfg = cfg = config_from_params(SyntheticObuConfig)
        self.t0 = cfg.t0 or rospy.get_time()
        self.world = DemoWorld()
        self.world.pedestrian = Mover((0.0, -5.0), velocity=(0.0, 1.2),
                                      delay_s=cfg.pedestrian_delay_s, loop_s=cfg.pedestrian_loop_s)
        if cfg.vehicle1_speed_mps:
            self.world.vehicles[0] = Mover((-45.0, -2.0), velocity=(cfg.vehicle1_speed_mps, 0.0),
                                           heading=0.0, loop_s=cfg.vehicle1_loop_s)
        self.pub = rospy.Publisher('obu/object_list', _list_class(), queue_size=2)
        rospy.loginfo('synthetic_obu: vehicle %d as station %d at %.1f Hz', cfg.vehicle_index + 1,
                      cfg.station_id, cfg.rate_hz)

    def run(self):
        r = rospy.Rate(self.cfg.rate_hz)
        while not rospy.is_shutdown():
            now = rospy.Time.now()
            olist = self.world.object_list(self.cfg.vehicle_index, self.cfg.station_id,
                                           now.to_sec() - self.t0, now.to_sec())
            msg = conversions.object_list_to_msg(olist)
            msg.header.stamp = now
            self.pub.publish(msg)
            try:
                r.sleep()
            except rospy.ROSInterruptException:
                break


def main():
    start_node('synthetic_obu', SyntheticObu).run()


def _list_class():
    from v2x_perception.msg import V2XObjectList

    return V2XObjectList


if __name__ == '__main__':
    main()
