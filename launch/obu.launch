<!-- Vehicle onboard unit (project issue 7): GPS, radar and camera sections and the OBU node,
     which publishes obu/object_list (V2XObjectList in the shared global frame) at the ETSI rate.
     Parameters: config/obu.yaml (README "OBU").
     Examples:
       roslaunch v2x_perception obu.launch station_id:=7 global_datum_lat:=50.78 global_datum_lon:=6.06 can_channel:=can0
       roslaunch v2x_perception obu.launch station_id:=7 global_datum_lat:=50.78 global_datum_lon:=6.06 can_log:=/data/radar.asc use_camera:=false
     Inputs: fix (sensor_msgs/NavSatFix), optional nav_odom (metric nav_msgs/Odometry),
     image_raw + depth + camera_info (remap with the camera_* args). -->
<launch>
  <arg name="station_id" default="1"/>
  <!-- The shared datum (every station, incl. the RSU, uses the same): origin of "map". -->
  <arg name="global_datum_lat"/>
  <arg name="global_datum_lon"/>
  <arg name="global_datum_alt" default="0.0"/>
  <!-- The vehicle's local ENU datum; "nan" = the first valid fix. -->
  <arg name="datum_lat" default="nan"/>
  <arg name="datum_lon" default="nan"/>
  <arg name="datum_alt" default="0.0"/>
  <!-- Radar: a python-can interface/channel, or a recorded log (candump .log, .asc, .blf...). -->
  <arg name="can_interface" default="socketcan"/>
  <arg name="can_channel" default="can0"/>
  <arg name="can_bitrate" default="500000"/>
  <arg name="can_log" default=""/>
  <arg name="replay_rate" default="1.0"/>
  <arg name="replay_start_time_s" default="0.0"/>
  <!-- Camera: empty model path = OpenCV's HOG people detector; else a YOLOv5 .onnx file. -->
  <arg name="use_camera" default="true"/>
  <arg name="detector_model" default=""/>
  <arg name="camera_image" default="camera/color/image_raw"/>
  <arg name="camera_depth" default="camera/aligned_depth_to_color/image_raw"/>
  <arg name="camera_info" default="camera/color/camera_info"/>
  <arg name="config" default="$(find v2x_perception)/config/obu.yaml"/>
  <arg name="output" default="screen"/>

  <rosparam command="load" file="$(arg config)"/>

  <node pkg="v2x_perception" type="geo_nav_transform_node" name="geo_nav_transform"
        output="$(arg output)">
    <param name="datum_lat_deg" value="$(arg datum_lat)"/>
    <param name="datum_lon_deg" value="$(arg datum_lon)"/>
    <param name="datum_alt_m" value="$(arg datum_alt)"/>
  </node>

  <node pkg="v2x_perception" type="global_frame_node" name="global_frame" output="$(arg output)"
        required="true">
    <param name="global_datum_lat_deg" value="$(arg global_datum_lat)"/>
    <param name="global_datum_lon_deg" value="$(arg global_datum_lon)"/>
    <param name="global_datum_alt_m" value="$(arg global_datum_alt)"/>
  </node>

  <node pkg="v2x_perception" type="ars408_radar_node" name="ars408_radar" output="$(arg output)">
    <param name="interface" value="$(arg can_interface)"/>
    <param name="channel" value="$(arg can_channel)"/>
    <param name="bitrate" value="$(arg can_bitrate)"/>
    <param name="log_file" value="$(arg can_log)"/>
    <param name="replay_rate" value="$(arg replay_rate)"/>
    <param name="replay_start_time_s" value="$(arg replay_start_time_s)"/>
    <remap from="odom" to="global_odom"/>
  </node>

  <node if="$(arg use_camera)" pkg="v2x_perception" type="camera_detector_node"
        name="camera_detector" output="$(arg output)">
    <param name="model_path" value="$(arg detector_model)"/>
    <remap from="image_raw" to="$(arg camera_image)"/>
    <remap from="depth" to="$(arg camera_depth)"/>
    <remap from="camera_info" to="$(arg camera_info)"/>
  </node>

  <node pkg="v2x_perception" type="obu_node" name="obu" output="$(arg output)" required="true">
    <param name="station_id" value="$(arg station_id)"/>
  </node>
</launch>
