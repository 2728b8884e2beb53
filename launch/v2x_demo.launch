<!-- V2X crossing demo on ONE ROS master for convenience (vehicles in namespaces vehicle1..3);
     the OBUs and the RSU still talk only over the signed UDP link on 127.0.0.1. The truck on the
     south kerb hides the waiting pedestrian from vehicle 1, which learns of it from the RSU:
       rostopic echo /vehicle1/rsu/objects   /vehicle1/rsu/advisory   /rsu/signal_state
     Keys are generated at demo time (never committed):
       v2x_keygen -d /tmp/v2x_demo_keys 1000 1 2 3, with its trust-yaml option writing
       /tmp/v2x_demo_keys/trust.yaml (the public keys only: the trust store of every node)
       roslaunch v2x_perception v2x_demo.launch keys:=/tmp/v2x_demo_keys
     scripts/v2x_demo runs the same scene with a separate ROS master per station. -->
<launch>
  <arg name="keys" default="/tmp/v2x_demo_keys"/>
  <arg name="port" default="47000"/>
  <arg name="pedestrian_delay_s" default="8.0"/>
  <arg name="vehicle1_speed_mps" default="6.0"/>

  <include file="$(find v2x_perception)/launch/rsu.launch">
    <arg name="bind_address" value="127.0.0.1"/>
    <arg name="port" value="$(arg port)"/>
    <arg name="private_key" value="$(arg keys)/station_1000.key.pem"/>
    <arg name="trust_store" value="$(arg keys)/trust.yaml"/>
  </include>

  <group ns="vehicle1">
    <include file="$(find v2x_perception)/launch/obu_link.launch">
      <arg name="station_id" value="1"/>
      <arg name="rsu_port" value="$(arg port)"/>
      <arg name="bind_address" value="127.0.0.1"/>
      <arg name="private_key" value="$(arg keys)/station_1.key.pem"/>
      <arg name="trust_store" value="$(arg keys)/trust.yaml"/>
    </include>
    <node pkg="v2x_perception" type="synthetic_obu" name="perception" output="screen">
      <param name="vehicle_index" value="0"/>
      <param name="station_id" value="1"/>
      <param name="pedestrian_delay_s" value="$(arg pedestrian_delay_s)"/>
      <param name="vehicle1_speed_mps" value="$(arg vehicle1_speed_mps)"/>
      <param name="vehicle1_loop_s" value="12.0"/>
    </node>
  </group>

  <group ns="vehicle2">
    <include file="$(find v2x_perception)/launch/obu_link.launch">
      <arg name="station_id" value="2"/>
      <arg name="rsu_port" value="$(arg port)"/>
      <arg name="bind_address" value="127.0.0.1"/>
      <arg name="private_key" value="$(arg keys)/station_2.key.pem"/>
      <arg name="trust_store" value="$(arg keys)/trust.yaml"/>
    </include>
    <node pkg="v2x_perception" type="synthetic_obu" name="perception" output="screen">
      <param name="vehicle_index" value="1"/>
      <param name="station_id" value="2"/>
      <param name="pedestrian_delay_s" value="$(arg pedestrian_delay_s)"/>
      <param name="vehicle1_speed_mps" value="$(arg vehicle1_speed_mps)"/>
      <param name="vehicle1_loop_s" value="12.0"/>
    </node>
  </group>

  <group ns="vehicle3">
    <include file="$(find v2x_perception)/launch/obu_link.launch">
      <arg name="station_id" value="3"/>
      <arg name="rsu_port" value="$(arg port)"/>
      <arg name="bind_address" value="127.0.0.1"/>
      <arg name="private_key" value="$(arg keys)/station_3.key.pem"/>
      <arg name="trust_store" value="$(arg keys)/trust.yaml"/>
    </include>
    <node pkg="v2x_perception" type="synthetic_obu" name="perception" output="screen">
      <param name="vehicle_index" value="2"/>
      <param name="station_id" value="3"/>
      <param name="pedestrian_delay_s" value="$(arg pedestrian_delay_s)"/>
      <param name="vehicle1_speed_mps" value="$(arg vehicle1_speed_mps)"/>
      <param name="vehicle1_loop_s" value="12.0"/>
    </node>
  </group>
</launch>
