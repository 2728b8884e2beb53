<!-- The pedestrian-crossing demo (headless): scenario simulator -> dynamic grid nodelet, recorded.
     make demo [SCENARIO=mixed] runs it and renders the PNGs; by hand:
     roslaunch v2x_perception demo.launch scenario:=occlusion output_dir:=/tmp/demo -->
<launch>
  <arg name="scenario" default="mixed"/>
  <arg name="real_time_factor" default="2.0"/>
  <arg name="output_dir" default="$(env HOME)/.ros"/>
  <arg name="rviz" default="false"/>
  <!-- > 0: the grids go out in full every this many s, as map_msgs/OccupancyGridUpdate in between -->
  <arg name="full_grid_period_s" default="0.0"/>
  <arg name="update_band_rows" default="0"/>  <!-- with full_grid_period_s > 0: updates per band of rows (0 = one box) -->
  <!-- a JSON file: topic_bandwidth measures what an rviz of the grids receives (bench_grid_bandwidth) -->
  <arg name="bandwidth_output" default=""/>

  <include file="$(find v2x_perception)/launch/scenario.launch">
    <arg name="scenario" value="$(arg scenario)"/>
    <arg name="real_time_factor" value="$(arg real_time_factor)"/>
    <!-- start sim time once the grid and the recorder listen -->
    <arg name="wait_for_subscribers" value="1"/>
    <arg name="wait_for_topics" value="[scan:2, ground_truth:2, tf:1]"/>
  </include>

  <include file="$(find v2x_perception)/launch/dynamic_grid.launch">
    <arg name="rviz" value="$(arg rviz)"/>
  </include>
  <!-- The chain in one manager (zero-copy): scan -> dynamic grid -> binary_grid -> prob_map. -->
  <include file="$(find v2x_perception)/launch/binary_grid_conversion.launch">
    <arg name="map" value="binary_grid"/>
    <arg name="start_manager" value="false"/>
  </include>
  <!-- Tracking and occupancy prediction on the dynamic grid, in the same manager. -->
  <node pkg="nodelet" type="nodelet" name="occupancy_prediction"
        args="load v2x_perception/OccupancyPredictionNodelet v2x_manager" output="screen">
    <rosparam command="load" file="$(find v2x_perception)/config/occupancy_prediction.yaml"/>
  </node>
  <!-- Validation of the prediction (dynamic occupancy only): tracked and paper_exact in the same
       manager, recorded with the ground truth to <scenario>_prediction.bag (prediction_report). -->
  <include file="$(find v2x_perception)/launch/prediction_eval.launch">
    <arg name="record_bag" value="$(arg output_dir)/$(arg scenario)_prediction.bag"/>
  </include>
  <param name="dynamic_grid/full_grid_period_s" value="$(arg full_grid_period_s)"/>
  <param name="occupancy_prediction/full_grid_period_s" value="$(arg full_grid_period_s)"/>
  <param name="dynamic_grid/update_band_rows" value="$(arg update_band_rows)"/>
  <param name="occupancy_prediction/update_band_rows" value="$(arg update_band_rows)"/>
  <param name="dynamic_grid/width_m" value="32.0"/>
  <param name="dynamic_grid/height_m" value="16.0"/>
  <param name="dynamic_grid/origin_x_m" value="-6.0"/>
  <param name="dynamic_grid/origin_y_m" value="-8.0"/>

  <node pkg="rosbag" type="record" name="demo_recorder"
        args="--lz4 -O $(arg output_dir)/$(arg scenario).bag /scan /tf /tf_static /ground_truth /prob_grid /dynamic_grid /static_grid /prob_map /tracked_objects /tracked_objects_markers"/>
  <node unless="$(eval arg('bandwidth_output') == '')" pkg="v2x_perception" type="topic_bandwidth" name="topic_bandwidth">
    <param name="output" value="$(arg bandwidth_output)"/>
    <rosparam param="topics">[prob_grid, prob_grid_updates, static_grid, static_grid_updates, dynamic_grid,
      dynamic_grid_updates, binary_grid, binary_grid_updates, predicted_grid, predicted_grid_updates]</rosparam>
  </node>
</launch>
