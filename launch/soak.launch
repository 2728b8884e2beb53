<!-- The soak run (tools/soak): the demo pipeline without recording, the scenario simulator at
     real time with a 50 Hz lidar (a scenario file tools/soak writes), the dynamic grid, the
     conversion and the prediction in one manager, and soak_monitor sampling every process's RSS
     and CPU and the dropped inputs. Ends with the scenario. -->
<launch>
  <arg name="scenario" default="mixed"/>            <!-- a scenario name or YAML path (tools/soak: 50 Hz) -->
  <arg name="output" default="$(optenv ROS_HOME /tmp)/soak.csv"/>  <!-- soak_monitor's CSV (and .json) -->
  <arg name="sample_period_s" default="10.0"/>
  <arg name="warmup_s" default="300.0"/>                <!-- RSS growth is counted after this -->
  <arg name="full_grid_period_s" default="0.0"/>        <!-- the grid's: 0 = full grids on every scan -->
  <arg name="grid_only" default="false"/>               <!-- the dynamic grid alone (no conversion, no prediction) -->
  <arg name="prediction_topic" default="predicted_occupancy"/>  <!-- what soak_monitor subscribes of the prediction -->

  <include file="$(find v2x_perception)/launch/scenario.launch">
    <arg name="scenario" value="$(arg scenario)"/>
    <arg name="real_time_factor" value="1.0"/>
    <arg name="wait_for_subscribers" value="1"/>
  </include>
  <include file="$(find v2x_perception)/launch/dynamic_grid.launch"/>
  <group unless="$(arg grid_only)">
  <include file="$(find v2x_perception)/launch/binary_grid_conversion.launch">
    <arg name="map" value="binary_grid"/>
    <arg name="start_manager" value="false"/>
  </include>
  <node pkg="nodelet" type="nodelet" name="occupancy_prediction"
        args="load v2x_perception/OccupancyPredictionNodelet v2x_manager" output="screen">
    <rosparam command="load" file="$(find v2x_perception)/config/occupancy_prediction.yaml"/>
  </node>
  </group>
  <param name="dynamic_grid/full_grid_period_s" value="$(arg full_grid_period_s)"/>
  <param name="dynamic_grid/update_band_rows" value="16"/>  <!-- as pioneer3dx.launch for rviz -->
  <param name="dynamic_grid/width_m" value="32.0"/>
  <param name="dynamic_grid/height_m" value="16.0"/>
  <param name="dynamic_grid/origin_x_m" value="-6.0"/>
  <param name="dynamic_grid/origin_y_m" value="-8.0"/>
  <!-- a subscriber on the prediction's output, so that it predicts (it skips without one) -->
  <node pkg="v2x_perception" type="soak_monitor" name="soak_monitor" output="screen">
    <param name="output" value="$(arg output)"/>
    <param name="sample_period_s" value="$(arg sample_period_s)"/>
    <param name="warmup_s" value="$(arg warmup_s)"/>
    <param name="prediction_topic" value="$(arg prediction_topic)"/>
  </node>
</launch>
