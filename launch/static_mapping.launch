<!-- 3D static mapping (OctoMap): a depth camera's point cloud -> StaticMappingNodelet.
     Subscribes `points` (sensor_msgs/PointCloud2); publishes `static_map`, `occupied_voxels`,
     `map_cloud`; services `static_mapping/save_map` and `static_mapping/load_map`.
     Example: roslaunch v2x_perception static_mapping.launch points:=/camera/depth/color/points
     With depth_to_points:=true, depth_image_proc (not in Debian) makes the cloud from a depth image. -->
<launch>
  <arg name="points" default="points"/>              <!-- PointCloud2 input -->
  <arg name="map_frame" default="map"/>
  <arg name="manager" default="static_mapping_manager"/>
  <arg name="start_manager" default="true"/>
  <arg name="depth_to_points" default="false"/>      <!-- depth_image_proc point_cloud_xyz -->
  <arg name="depth_image" default="camera/depth/image_rect_raw"/>
  <arg name="depth_camera_info" default="camera/depth/camera_info"/>
  <arg name="rviz" default="false"/>

  <node if="$(arg start_manager)" pkg="nodelet" type="nodelet" name="$(arg manager)" args="manager"
        output="screen"/>
  <node if="$(arg depth_to_points)" pkg="nodelet" type="nodelet" name="depth_to_points"
        args="load depth_image_proc/point_cloud_xyz $(arg manager)">
    <remap from="image_rect" to="$(arg depth_image)"/>
    <remap from="camera_info" to="$(arg depth_camera_info)"/>
    <remap from="points" to="$(arg points)"/>
  </node>
  <node pkg="nodelet" type="nodelet" name="static_mapping"
        args="load v2x_perception/StaticMappingNodelet $(arg manager)" output="screen">
    <param name="map_frame" value="$(arg map_frame)"/>
    <remap from="points" to="$(arg points)"/>
  </node>
  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz"
        args="-d $(find v2x_perception)/rviz/static_mapping.rviz"/>
</launch>
