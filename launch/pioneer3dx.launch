<!-- Pioneer 3DX with a SICK 2D lidar (the paper's robot): laser mount tf, the dynamic grid and the
     occupancy prediction in one nodelet manager, and optionally the base driver, the SICK driver,
     Gmapping with the paper's settings and rviz. The drivers, Gmapping and rviz are not in Debian:
     each is off by default, so the file starts without them.
     Example (robot): roslaunch v2x_perception pioneer3dx.launch rosaria:=true lms1xx:=true
                      laser_host:=192.168.0.1 gmapping:=true grid_frame:=map rviz:=true -->
<launch>
  <!-- optional drivers and tools (default off) -->
  <arg name="rosaria" default="false"/>        <!-- base driver: rosaria (RosAria node) -->
  <arg name="p2os" default="false"/>           <!-- base driver: p2os_driver (use one of the two) -->
  <arg name="robot_port" default="/dev/ttyUSB0"/>  <!-- serial port of the Pioneer -->
  <arg name="sick_scan" default="false"/>      <!-- SICK driver: sick_scan (TiM/LMS1xx/LMS5xx...) -->
  <arg name="sick_scanner_type" default="sick_lms_1xx"/>
  <arg name="lms1xx" default="false"/>         <!-- SICK driver: lms1xx (LMS1xx over Ethernet) -->
  <arg name="laser_host" default="192.168.0.1"/>   <!-- IP of an Ethernet SICK -->
  <arg name="gmapping" default="false"/>       <!-- slam_gmapping with the paper's settings -->
  <arg name="rviz" default="false"/>

  <!-- frames and topics -->
  <arg name="scan" default="scan"/>
  <arg name="base_frame" default="base_link"/>
  <arg name="odom_frame" default="odom"/>
  <arg name="laser_frame" default="laser"/>
  <!-- grid frame: odom without Gmapping (the driver's odometry), map with it -->
  <arg name="grid_frame" default="odom"/>
  <!-- laser mount on the base [m, rad] (a SICK LMS on a Pioneer 3DX top plate) -->
  <arg name="laser_x_m" default="0.16"/>
  <arg name="laser_y_m" default="0.0"/>
  <arg name="laser_z_m" default="0.30"/>
  <arg name="laser_yaw_deg" default="0.0"/>
  <arg name="manager" default="v2x_manager"/>

  <node if="$(arg rosaria)" pkg="rosaria" type="RosAria" name="RosAria" output="screen">
    <param name="port" value="$(arg robot_port)"/>
    <param name="odom_frame" value="$(arg odom_frame)"/>
    <param name="base_link_frame" value="$(arg base_frame)"/>
  </node>
  <node if="$(arg p2os)" pkg="p2os_driver" type="p2os_driver" name="p2os_driver" output="screen">
    <param name="port" value="$(arg robot_port)"/>
  </node>

  <node if="$(arg sick_scan)" pkg="sick_scan" type="sick_generic_caller" name="sick_scan" output="screen">
    <param name="scanner_type" value="$(arg sick_scanner_type)"/>
    <param name="hostname" value="$(arg laser_host)"/>
    <param name="frame_id" value="$(arg laser_frame)"/>
    <remap from="scan" to="$(arg scan)"/>
  </node>
  <node if="$(arg lms1xx)" pkg="lms1xx" type="LMS1xx_node" name="lms1xx" output="screen">
    <param name="host" value="$(arg laser_host)"/>
    <param name="frame_id" value="$(arg laser_frame)"/>
    <remap from="scan" to="$(arg scan)"/>
  </node>

  <node pkg="v2x_perception" type="mount_tf_publisher" name="laser_mount_tf">
    <param name="parent_frame" value="$(arg base_frame)"/>
    <param name="child_frame" value="$(arg laser_frame)"/>
    <rosparam param="xyz_m" subst_value="true">[$(arg laser_x_m), $(arg laser_y_m), $(arg laser_z_m)]</rosparam>
    <rosparam param="rpy_deg" subst_value="true">[0.0, 0.0, $(arg laser_yaw_deg)]</rosparam>
  </node>

  <!-- Gmapping with the paper's settings: occupied threshold 0.25, resolution (delta) 0.05 m -->
  <node if="$(arg gmapping)" pkg="gmapping" type="slam_gmapping" name="slam_gmapping" output="screen">
    <param name="base_frame" value="$(arg base_frame)"/>
    <param name="odom_frame" value="$(arg odom_frame)"/>
    <param name="map_frame" value="map"/>
    <param name="occ_thresh" value="0.25"/>
    <param name="delta" value="0.05"/>
    <remap from="scan" to="$(arg scan)"/>
  </node>

  <!-- our nodelets in one manager: dynamic grid (scan) -> occupancy prediction -->
  <include file="$(find v2x_perception)/launch/dynamic_grid.launch">
    <arg name="scan" value="$(arg scan)"/>
    <arg name="grid_frame" value="$(arg grid_frame)"/>
    <arg name="manager" value="$(arg manager)"/>
    <arg name="rviz" value="$(arg rviz)"/>
  </include>
  <node pkg="nodelet" type="nodelet" name="occupancy_prediction"
        args="load v2x_perception/OccupancyPredictionNodelet $(arg manager)" output="screen">
    <rosparam command="load" file="$(find v2x_perception)/config/occupancy_prediction.yaml"/>
  </node>
</launch>
