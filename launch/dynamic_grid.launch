<!-- Dynamic probabilistic occupancy grid from a 2D lidar (sensor_msgs/LaserScan).
     Starts a nodelet manager (or joins an existing one), the DynamicGridNodelet and, optionally, rviz.
     Example: roslaunch v2x_perception dynamic_grid.launch scan:=/front/scan rviz:=true -->
<launch>
  <arg name="scan" default="scan"/>                 <!-- LaserScan topic -->
  <arg name="grid_frame" default="map"/>
  <arg name="manager" default="v2x_manager"/>       <!-- nodelet manager name -->
  <arg name="start_manager" default="true"/>        <!-- false: load into an existing manager -->
  <arg name="rviz" default="false"/>
  <arg name="config" default="$(find v2x_perception)/config/dynamic_grid.yaml"/>

  <node if="$(arg start_manager)" pkg="nodelet" type="nodelet" name="$(arg manager)" args="manager"
        output="screen"/>
  <node pkg="nodelet" type="nodelet" name="dynamic_grid" args="load v2x_perception/DynamicGridNodelet $(arg manager)"
        output="screen">
    <rosparam command="load" file="$(arg config)"/>
    <param name="grid_frame" value="$(arg grid_frame)"/>
    <remap from="scan" to="$(arg scan)"/>
  </node>
  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" args="-d $(find v2x_perception)/rviz/occupancy.rviz"/>
</launch>
