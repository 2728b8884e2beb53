<!-- Software in the loop with Carla (issue 9): carla_bridge (the paper's crossing scene, 64-channel
     lidar, DVS camera) -> PointCloudGridNodelet (cloud -> binary grid + LaserScan) -> dynamic grid
     and occupancy prediction in one manager; dvs_event_node renders Carla's event stream.
     Needs a Carla 0.9.x server (./CarlaUE4.sh) and the carla Python client of the same version.
     Example: roslaunch v2x_perception sil.launch carla_host:=192.168.0.10 rviz:=true -->
<launch>
  <arg name="carla_host" default="127.0.0.1"/>
  <arg name="carla_port" default="2000"/>
  <arg name="carla_timeout_s" default="10.0"/>
  <arg name="carla_map" default=""/>                <!-- "" keeps the loaded map -->
  <arg name="manager" default="v2x_manager"/>
  <arg name="dvs_width_px" default="640"/>
  <arg name="dvs_height_px" default="480"/>
  <arg name="rviz" default="false"/>

  <param name="/use_sim_time" value="true"/>         <!-- carla_bridge publishes /clock -->

  <node pkg="v2x_perception" type="carla_bridge" name="carla_bridge" output="screen" required="true">
    <param name="host" value="$(arg carla_host)"/>
    <param name="port" value="$(arg carla_port)"/>
    <param name="timeout_s" value="$(arg carla_timeout_s)"/>
    <param name="map" value="$(arg carla_map)"/>
    <param name="dvs_width_px" value="$(arg dvs_width_px)"/>
    <param name="dvs_height_px" value="$(arg dvs_height_px)"/>
  </node>

  <!-- 3D lidar -> 2D: binary grid `cloud_binary_grid` and `cloud_scan`, the dynamic grid's input -->
  <include file="$(find v2x_perception)/launch/dynamic_grid.launch">
    <arg name="scan" value="cloud_scan"/>
    <arg name="grid_frame" value="map"/>
    <arg name="manager" value="$(arg manager)"/>
  </include>
  <node pkg="nodelet" type="nodelet" name="point_cloud_grid"
        args="load v2x_perception/PointCloudGridNodelet $(arg manager)" output="screen">
    <remap from="points" to="carla/lidar/points"/>
  </node>
  <node pkg="nodelet" type="nodelet" name="occupancy_prediction"
        args="load v2x_perception/OccupancyPredictionNodelet $(arg manager)" output="screen">
    <rosparam command="load" file="$(find v2x_perception)/config/occupancy_prediction.yaml"/>
  </node>

  <node pkg="v2x_perception" type="dvs_event_node" name="dvs_event_node" output="screen">
    <param name="subscribe_carla_events" value="true"/>
    <param name="event_width_px" value="$(arg dvs_width_px)"/>
    <param name="event_height_px" value="$(arg dvs_height_px)"/>
    <remap from="dvs/events_in" to="carla/dvs/events"/>
  </node>

  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" args="-d $(find v2x_perception)/rviz/sil.rviz"/>
</launch>
