<!-- Roadside unit: fusion, per-vehicle polar filtering, traffic optimizer and advisories,
     talking to the OBUs over the signed UDP link. Parameters: config/rsu.yaml (README "rsu_node").
     Example:
       v2x_keygen -d /tmp/v2x_keys 1000 1 2 3
       roslaunch v2x_perception rsu.launch private_key:=/tmp/v2x_keys/station_1000.key.pem \
                 trust_store:=/tmp/v2x_keys -->
<launch>
  <arg name="station_id" default="1000"/>
  <arg name="bind_address" default="0.0.0.0"/>
  <arg name="port" default="47000"/>
  <arg name="private_key" default=""/>
  <arg name="trust_store" default=""/>
  <arg name="expiry_s" default="1.0"/>
  <arg name="config" default="$(find v2x_perception)/config/rsu.yaml"/>
  <!-- udp (direct) or mqtt (through the broker: config/link_mqtt.yaml, README) -->
  <arg name="transport" default="udp"/>
  <arg name="broker_host" default="127.0.0.1"/>
  <arg name="broker_port" default="1883"/>
  <arg name="mqtt_config" default="$(find v2x_perception)/config/link_mqtt.yaml"/>
  <arg name="output" default="screen"/>

  <node pkg="v2x_perception" type="rsu_node" name="rsu" output="$(arg output)" required="true">
    <rosparam command="load" file="$(arg config)"/>
    <rosparam command="load" file="$(arg mqtt_config)"/>
    <param name="transport" value="$(arg transport)"/>
    <param name="broker_host" value="$(arg broker_host)"/>
    <param name="broker_port" type="int" value="$(arg broker_port)"/>
    <param name="station_id" value="$(arg station_id)"/>
    <param name="bind_address" value="$(arg bind_address)"/>
    <param name="port" value="$(arg port)"/>
    <param name="private_key" value="$(arg private_key)"/>
    <param name="trust_store" value="$(arg trust_store)"/>
    <param name="expiry_s" value="$(arg expiry_s)"/>
  </node>
</launch>
