<!-- One simulated vehicle of the cooperative scene (issue 15), on its own ROS master: the real
     DynamicGridNodelet and OccupancyPredictionNodelet on the simulated lidar, and with v2x:=true
     the OBU node (its lidar tracks -> obu/object_list) and the signed link to the RSU
     (rsu/objects -> the prediction). The scene itself (scenario_node with ~ego_pose and
     ~wall_epoch_s) and the recorder are started by v2x_cooperative_demo once every station is up.
     By hand, with an RSU from rsu.launch:
       roslaunch -p 11412 v2x_perception v2x_vehicle_sim.launch station_id:=1 v2x:=true \
                 private_key:=/tmp/keys/station_1.key.pem trust_store:=/tmp/keys
       rosrun v2x_perception scenario_node _scenario:=v2x_crossing _publish_global_odom:=true -->
<launch>
  <arg name="station_id" default="1"/>
  <arg name="v2x" default="false"/>
  <arg name="rsu_address" default="127.0.0.1"/>
  <arg name="rsu_port" default="47000"/>
  <arg name="rsu_station_id" default="1000"/>
  <arg name="private_key" default=""/>
  <arg name="trust_store" default=""/>
  <!-- The grid: a fixed window of map around the crossing. -->
  <arg name="width_m" default="20.0"/>
  <arg name="height_m" default="16.0"/>
  <arg name="origin_x_m" default="-4.0"/>
  <arg name="origin_y_m" default="-10.0"/>
  <arg name="output" default="log"/>

  <param name="/use_sim_time" value="true"/>
  <node pkg="nodelet" type="nodelet" name="v2x_manager" args="manager" output="$(arg output)"/>
  <node pkg="nodelet" type="nodelet" name="dynamic_grid" args="load v2x_perception/DynamicGridNodelet v2x_manager"
        output="$(arg output)">
    <rosparam command="load" file="$(find v2x_perception)/config/dynamic_grid.yaml"/>
    <param name="grid_frame" value="map"/>
    <param name="width_m" value="$(arg width_m)"/>
    <param name="height_m" value="$(arg height_m)"/>
    <param name="origin_x_m" value="$(arg origin_x_m)"/>
    <param name="origin_y_m" value="$(arg origin_y_m)"/>
  </node>
  <node pkg="nodelet" type="nodelet" name="occupancy_prediction"
        args="load v2x_perception/OccupancyPredictionNodelet v2x_manager" output="$(arg output)">
    <rosparam command="load" file="$(find v2x_perception)/config/occupancy_prediction.yaml"/>
    <param name="use_v2x" value="$(arg v2x)"/>
    <param name="v2x_own_station_id" value="$(arg station_id)"/>
    <!-- RSU lists are stamped at its fusion cycle, between two scans of this vehicle. -->
    <param name="tf_timeout_s" value="0.1"/>
    <!-- predicted_grid: horizon 0, the total with the V2X objects (the recorder scores it). -->
    <param name="display_horizon_s" value="0.0"/>
  </node>
  <group if="$(arg v2x)">
    <!-- Its "obu:" section becomes the OBU node's private parameters (as in obu.launch). -->
    <rosparam command="load" file="$(find v2x_perception)/config/obu.yaml"/>
    <node pkg="v2x_perception" type="obu_node" name="obu" output="$(arg output)">
      <param name="station_id" value="$(arg station_id)"/>
      <param name="global_frame" value="map"/>
      <!-- A pedestrian's new track leaves at once (at most every 100 ms, T_GenCpmMin). -->
      <param name="send_on_vru_update" value="true"/>
    </node>
    <include file="$(find v2x_perception)/launch/obu_link.launch">
      <arg name="station_id" value="$(arg station_id)"/>
      <arg name="rsu_address" value="$(arg rsu_address)"/>
      <arg name="rsu_port" value="$(arg rsu_port)"/>
      <arg name="rsu_station_id" value="$(arg rsu_station_id)"/>
      <arg name="bind_address" value="127.0.0.1"/>
      <arg name="private_key" value="$(arg private_key)"/>
      <arg name="trust_store" value="$(arg trust_store)"/>
      <arg name="output" value="$(arg output)"/>
    </include>
  </group>
</launch>
