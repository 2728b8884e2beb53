"""rospy OBU side of the link: sends the vehicle's object list to the RSU and republishes what
the RSU sends back. See the README section "obu_link_node" for topics and parameters.
"""

import dataclasses

import rospy

from v2x_perception.link.envelope import MsgType
from v2x_perception.link.ros_link import LinkConfig, LinkNode, preserialised
from v2x_perception.link.transport import DEFAULT_PORT, format_address, parse_address
from v2x_perception.node_runner import config_from_params, run_node
from v2x_perception.v2x import list_writer


#: The RSU accepted by default (config/obu_link.yaml, README); 0 would accept any trusted station.
DEFAULT_RSU_STATION_ID = 1000


@dataclasses.dataclass
class ObuLinkConfig:
    """The obu_link_node's own private parameters (field = parameter name; the link's are
    LinkNode's), checked at start: ``rsu_address`` "host" or "host:port" (then that port)."""

    rsu_address: str = '127.0.0.1'
    rsu_port: int = DEFAULT_PORT
    rsu_station_id: int = DEFAULT_RSU_STATION_ID

    def __post_init__(self):
        if not self.rsu_address:
            raise ValueError('~rsu_address must not be empty')
        if not 0 < self.rsu_port < 65536:
            raise ValueError('~rsu_port must be in 1..65535, got %r' % self.rsu_port)
        if self.rsu_station_id < 0:
            raise ValueError('~rsu_station_id must be >= 0 (0: any trusted station), got %r'
                             % self.rsu_station_id)


class ObuLinkNode:
    def __init__(self):
        from v2x_perception.msg import Advisory, SignalState, V2XObjectList

        cfg = config_from_params(ObuLinkConfig, also_read_by=(LinkConfig,))
        self.rsu_address = parse_address(cfg.rsu_address, cfg.rsu_port)
        self.rsu_station_id = cfg.rsu_station_id
        self.objects_pub = rospy.Publisher('rsu/objects', V2XObjectList, queue_size=5)
        self.advisory_pub = rospy.Publisher('rsu/advisory', Advisory, queue_size=5)
        self.signal_pub = rospy.Publisher('rsu/signal_state', SignalState, queue_size=5,
                                          latch=True)
        self.pubs = {MsgType.OBJECT_LIST_DOWN: self.objects_pub,
                     MsgType.ADVISORY: self.advisory_pub, MsgType.SIGNAL_STATE: self.signal_pub}
        self.sent = self.received = 0
        self.link = LinkNode(rospy.get_name(), self._on_receive)
        # UDP: the RSU's address; MQTT: the up topic of each area (the broker's RSUs); with
        # tiles, those within ~share_radius_m of the vehicle, from its first list on.
        self.uplinks = self.link.uplink_addresses(self.rsu_address)
        self.tiles = self.link.config.tiles()
        self.home = None
        self.link.status_values = lambda: {'rsu': ', '.join(format_address(a) for a in self.uplinks),
                                           'home_tile': self.home or '-',
                                           'lists_sent': self.sent,
                                           'messages_received': self.received}
        self.sub = rospy.Subscriber('obu/object_list', V2XObjectList, self._on_list,
                                    queue_size=2)
        self.link.start()

    def _on_list(self, msg):
        if msg.station_id and msg.station_id != self.link.station_id:
            rospy.logwarn_throttle(10.0, 'obu_link: list of station %d sent as %d (~station_id)'
                                   % (msg.station_id, self.link.station_id))
        if self.tiles is not None:
            self._follow_tiles(msg.ego_pose.pose.position)
        for addr in self.uplinks:
            if self.link.send(MsgType.OBJECT_LIST_UP, msg, addr, self.rsu_station_id):
                self.sent += 1

    def _follow_tiles(self, position):
        """Home tile and the tiles to send to, from the vehicle's position in the list (the
        global frame the tiles are laid in)."""
        try:
            near = self.tiles.tiles_within(position.x, position.y, self.link.config.share_radius_m)
        except ValueError as e:  # a non-finite ego position: keep the tiles of the last list
            self.link.count('bad_ego_position')
            rospy.logwarn_throttle(10.0, 'obu_link: %s; tiles unchanged' % e)
            return
        if near[0] != self.home:
            rospy.loginfo('obu_link: home tile %s (was %s), sending to %s', near[0], self.home, near)
            self.home = near[0]
            self.link.set_areas([self.home])  # served by the home tile's RSU only
        self.uplinks = self.link.uplink_addresses(None, near)

    def _on_receive(self, msg_type, msg, envelopes, addr):
        sender = envelopes[0].station_id
        if self.rsu_station_id and sender != self.rsu_station_id:
            self.link.count('not_from_rsu')
            rospy.logwarn_throttle(5.0, 'obu_link: ignoring %s from station %d (RSU is %d)' % (
                msg_type.name, sender, self.rsu_station_id))
            return
        pub = self.pubs.get(msg_type)
        if pub is None:
            self.link.count('unexpected_type')
            return
        if msg_type == MsgType.OBJECT_LIST_DOWN:
            msg = preserialised(list_writer.write_list(msg))
        self.received += 1
        pub.publish(msg)


def main():
    run_node('obu_link', ObuLinkNode)
