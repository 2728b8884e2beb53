<!-- OBU side of the OBU<->RSU link (one per vehicle, on the vehicle's own ROS master):
     subscribes obu/object_list and sends it to the RSU; republishes the RSU's filtered list on
     rsu/objects, its advisory on rsu/advisory and the signal on rsu/signal_state.
     Parameters: config/obu_link.yaml (README "obu_link_node"). -->
<launch>
  <arg name="station_id"/>
  <arg name="rsu_address" default="127.0.0.1"/>
  <arg name="rsu_port" default="47000"/>
  <arg name="rsu_station_id" default="1000"/>
  <arg name="bind_address" default="0.0.0.0"/>
  <arg name="port" default="0"/>
  <arg name="private_key" default=""/>
  <arg name="trust_store" default=""/>
  <arg name="config" default="$(find v2x_perception)/config/obu_link.yaml"/>
  <!-- udp (direct) or mqtt (through the broker: config/link_mqtt.yaml, README) -->
  <arg name="transport" default="udp"/>
  <arg name="broker_host" default="127.0.0.1"/>
  <arg name="broker_port" default="1883"/>
  <arg name="mqtt_config" default="$(find v2x_perception)/config/link_mqtt.yaml"/>
  <arg name="output" default="screen"/>

  <node pkg="v2x_perception" type="obu_link_node" name="obu_link" output="$(arg output)"
        required="true">
    <rosparam command="load" file="$(arg config)"/>
    <rosparam command="load" file="$(arg mqtt_config)"/>
    <param name="transport" value="$(arg transport)"/>
    <param name="broker_host" value="$(arg broker_host)"/>
    <param name="broker_port" type="int" value="$(arg broker_port)"/>
    <param name="station_id" value="$(arg station_id)"/>
    <param name="rsu_address" value="$(arg rsu_address)"/>
    <param name="rsu_port" value="$(arg rsu_port)"/>
    <param name="rsu_station_id" value="$(arg rsu_station_id)"/>
    <param name="bind_address" value="$(arg bind_address)"/>
    <param name="port" value="$(arg port)"/>
    <param name="private_key" value="$(arg private_key)"/>
    <param name="trust_store" value="$(arg trust_store)"/>
  </node>
</launch>
