<!-- Pioneer 3DX with a SICK 2D lidar (the paper's robot): its URDF (robot_state_publisher) and the
     pipeline in one nodelet manager, assembled by switches:
       prediction (default true): laser -> dynamic grid -> occupancy prediction;
       gmapping: Gmapping's /map -> BinaryGridConversionNodelet (prob_map) -> the prediction's static
                 layer (without it: the dynamic grid's own static_grid);
       v2x: the OBU (obu.launch, on the prediction's tracked_objects) and the link to an RSU
            (obu_link.launch: obu/object_list out, rsu/objects in, fused by the prediction); station
            id, datums, keys and the RSU's address are args;
       rviz: rviz/prediction.rviz (fixed frame grid_frame) with the prediction, else rviz/occupancy.rviz;
     and the optional base driver and SICK driver. The drivers, Gmapping and rviz are not in Debian:
     each is off by default, so the file starts without them.
     Example (robot): roslaunch v2x_perception pioneer3dx.launch rosaria:=true lms1xx:=true
                      laser_host:=192.168.0.1 gmapping:=true grid_frame:=map rviz:=true
     With V2X:        ... v2x:=true station_id:=7 global_datum_lat:=50.78 global_datum_lon:=6.06
                      v2x_keys:=/path/from/v2x_keygen rsu_address:=192.168.0.10 -->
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
  <arg name="rviz" default="false"/>         <!-- rviz/prediction.rviz (occupancy.rviz with prediction:=false) -->
  <arg name="move_base" default="false"/>    <!-- move_base on prob_grid + predicted_grid (config/move_base/) -->
  <!-- pipeline switches -->
  <arg name="prediction" default="true"/>    <!-- OccupancyPredictionNodelet on the dynamic grid -->
  <arg name="v2x" default="false"/>          <!-- the OBU and the link to an RSU -->

  <!-- V2X (v2x:=true): this vehicle's station, the datum shared with the RSU, keys, the RSU -->
  <arg name="station_id" default="1"/>             <!-- this vehicle's ETSI StationID -->
  <arg name="global_datum_lat" default="nan"/>     <!-- shared datum [deg]: needed with v2x:=true -->
  <arg name="global_datum_lon" default="nan"/>     <!-- (global_frame_node stops, saying so, without it) -->
  <arg name="global_datum_alt" default="0.0"/>
  <arg name="datum_lat" default="nan"/>            <!-- the local ENU datum; nan = the first valid fix -->
  <arg name="datum_lon" default="nan"/>
  <arg name="datum_alt" default="0.0"/>
  <!-- keys: a v2x_keygen directory (station_<id>.key.pem, station_<id>.pub.pem); "" = unsigned -->
  <arg name="v2x_keys" default=""/>
  <arg name="private_key" default="$(eval '' if arg('v2x_keys') == '' else arg('v2x_keys') + '/station_' + str(arg('station_id')) + '.key.pem')"/>
  <arg name="trust_store" default="$(arg v2x_keys)"/>
  <arg name="rsu_address" default="127.0.0.1"/>
  <arg name="rsu_port" default="47000"/>
  <arg name="rsu_station_id" default="1000"/>
  <arg name="v2x_bind_address" default="0.0.0.0"/>  <!-- local UDP address the RSU replies to -->
  <!-- OBU sensor sections: radar (python-can interface/channel or a CAN log), camera -->
  <arg name="can_interface" default="socketcan"/>
  <arg name="can_channel" default="can0"/>
  <arg name="can_log" default=""/>
  <arg name="obu_camera" default="false"/>

  <!-- frames and topics -->
  <arg name="scan" default="scan"/>
  <arg name="base_frame" default="base_link"/>
  <arg name="odom_frame" default="odom"/>
  <arg name="laser_frame" default="laser"/>
  <!-- grid frame: odom without Gmapping (the driver's odometry), map with it -->
  <arg name="grid_frame" default="odom"/>
  <!-- the robot's description: base, lidar, radar and camera mounts as fixed joints, published on
       /tf_static by robot_state_publisher and shown by rviz's RobotModel -->
  <arg name="robot_description" default="$(find v2x_perception)/urdf/pioneer3dx.urdf"/>
  <!-- V2X frames (REP 105): the shared global frame of the OBU and the RSU, and where the GPS chain
       global -> enu ends: in odom (the driver's odom -> base_link stays), or, with Gmapping, in its
       map (then the global frame needs its own name) -->
  <arg name="v2x_global_frame" default="$(eval 'v2x_map' if arg('gmapping') else 'map')"/>
  <arg name="v2x_attach_frame" default="$(eval 'map' if arg('gmapping') else arg('odom_frame'))"/>
  <arg name="manager" default="v2x_manager"/>
  <!-- grids to a remote rviz / move_base: in full every this many s, as _updates in between; 0 = in
       full after every scan (costs 5 MB/s per 640 x 320 layer at 25 Hz) -->
  <arg name="full_grid_period_s" default="5.0"/>
  <!-- updates per band of this many rows for rviz over a network (50x less than one box per scan);
       0 = one box per scan, which costmap_2d's StaticLayer needs (it applies the last window only) -->
  <arg name="update_band_rows" default="$(eval 0 if arg('move_base') else 16)"/>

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

  <param name="robot_description" textfile="$(arg robot_description)"/>
  <node pkg="robot_state_publisher" type="robot_state_publisher" name="robot_state_publisher"/>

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
    <arg name="rviz" value="$(eval arg('rviz') and not arg('prediction'))"/>
  </include>
  <param name="dynamic_grid/full_grid_period_s" value="$(arg full_grid_period_s)"/>
  <param name="dynamic_grid/update_band_rows" value="$(arg update_band_rows)"/>
  <!-- Gmapping's map -> the probabilistic grid (prob_map), the prediction's static layer -->
  <include if="$(arg gmapping)" file="$(find v2x_perception)/launch/binary_grid_conversion.launch">
    <arg name="map" value="map"/>
    <arg name="manager" value="$(arg manager)"/>
    <arg name="start_manager" value="false"/>
  </include>
  <node if="$(arg prediction)" pkg="nodelet" type="nodelet" name="occupancy_prediction"
        args="load v2x_perception/OccupancyPredictionNodelet $(arg manager)" output="screen">
    <rosparam command="load" file="$(find v2x_perception)/config/occupancy_prediction.yaml"/>
    <param name="static_grid_topic" value="$(eval 'prob_map' if arg('gmapping') else 'static_grid')"/>
    <param name="use_v2x" value="$(arg v2x)"/>
    <param name="v2x_own_station_id" value="$(arg station_id)"/>
    <param name="full_grid_period_s" value="$(arg full_grid_period_s)"/>
    <param name="update_band_rows" value="$(arg update_band_rows)"/>
  </node>
  <node if="$(eval arg('rviz') and arg('prediction'))" pkg="rviz" type="rviz" name="rviz"
        args="-d $(find v2x_perception)/rviz/prediction.rviz -f $(arg grid_frame)"/>

  <!-- move_base (not in Debian) with costmap_2d StaticLayers on the grids: prob_grid without the
       trinary flattening, and predicted_grid as the time-aware layer (config/move_base/) -->
  <node if="$(arg move_base)" pkg="move_base" type="move_base" name="move_base" output="screen">
    <rosparam command="load" file="$(find v2x_perception)/config/move_base/costmap_common.yaml" ns="global_costmap"/>
    <rosparam command="load" file="$(find v2x_perception)/config/move_base/costmap_common.yaml" ns="local_costmap"/>
    <rosparam command="load" file="$(find v2x_perception)/config/move_base/global_costmap.yaml"/>
    <rosparam command="load" file="$(find v2x_perception)/config/move_base/local_costmap.yaml"/>
    <param name="global_costmap/global_frame" value="$(arg grid_frame)"/>
    <param name="local_costmap/global_frame" value="$(arg odom_frame)"/>
  </node>

  <!-- V2X: the OBU (tracked_objects, radar, camera -> obu/object_list) and its link to the RSU
       (obu/object_list -> RSU; the RSU's list -> rsu/objects, fused by the prediction) -->
  <include if="$(arg v2x)" file="$(find v2x_perception)/launch/obu.launch">
    <arg name="station_id" value="$(arg station_id)"/>
    <arg name="global_datum_lat" value="$(arg global_datum_lat)"/>
    <arg name="global_datum_lon" value="$(arg global_datum_lon)"/>
    <arg name="global_datum_alt" value="$(arg global_datum_alt)"/>
    <arg name="datum_lat" value="$(arg datum_lat)"/>
    <arg name="datum_lon" value="$(arg datum_lon)"/>
    <arg name="datum_alt" value="$(arg datum_alt)"/>
    <arg name="can_interface" value="$(arg can_interface)"/>
    <arg name="can_channel" value="$(arg can_channel)"/>
    <arg name="can_log" value="$(arg can_log)"/>
    <arg name="use_camera" value="$(arg obu_camera)"/>
  </include>
  <group if="$(arg v2x)">
    <!-- the URDF holds the radar and camera mounts; the GPS chain follows REP 105 (see above) -->
    <param name="ars408_radar/publish_mount_tf" value="false"/>
    <param name="camera_detector/publish_mount_tf" value="false"/>
    <param name="global_frame/global_frame" value="$(arg v2x_global_frame)"/>
    <param name="global_frame/base_parent_frame" value="$(arg v2x_attach_frame)"/>
    <param name="obu/global_frame" value="$(arg v2x_global_frame)"/>
    <param name="camera_detector/target_frame" value="$(arg v2x_global_frame)"/>
  </group>
  <include if="$(arg v2x)" file="$(find v2x_perception)/launch/obu_link.launch">
    <arg name="station_id" value="$(arg station_id)"/>
    <arg name="rsu_address" value="$(arg rsu_address)"/>
    <arg name="rsu_port" value="$(arg rsu_port)"/>
    <arg name="rsu_station_id" value="$(arg rsu_station_id)"/>
    <arg name="bind_address" value="$(arg v2x_bind_address)"/>
    <arg name="private_key" value="$(arg private_key)"/>
    <arg name="trust_store" value="$(arg trust_store)"/>
  </include>
</launch>
