<!-- Pedestrian-crossing scenario simulator (project issue 3).
     Publishes /clock (this launch sets /use_sim_time), /tf, /tf_static, scan and ground_truth;
     the launch ends when the scenario is over (the node is required).
     Example: roslaunch v2x_perception scenario.launch scenario:=occlusion real_time_factor:=0 record:=true -->
<launch>
  <!-- Shipped scenario name (scenarios/<name>.yaml) or path to a scenario YAML file. -->
  <arg name="scenario" default="mixed"/>
  <!-- Sim seconds per wall second; 0 = as fast as possible. -->
  <arg name="real_time_factor" default="1.0"/>
  <!-- Simulated duration override [s]; 0 = the scenario's duration_s. -->
  <arg name="duration_s" default="0"/>
  <!-- Record everything to $(arg output_dir)/<scenario>.bag. -->
  <arg name="record" default="false"/>
  <arg name="output_dir" default="$(env HOME)/.ros"/>
  <!-- Bag file name (without .bag); defaults to the scenario argument. -->
  <arg name="bag_name" default="$(arg scenario)"/>
  <!-- Wait (wall clock) for this many subscribers on scan before starting sim time. With
       record:=true set it to 1 so the recorder misses nothing. -->
  <arg name="wait_for_subscribers" default="$(eval 1 if arg('record') else 0)"/>

  <!-- Topics to wait for: names (wait_for_subscribers each) or "name:count". -->
  <arg name="wait_for_topics" default="$(eval '[scan, ground_truth, tf]' if arg('record') else '[scan]')"/>

  <param name="/use_sim_time" value="true"/>

  <node pkg="v2x_perception" type="scenario_node" name="scenario_node" output="screen"
        required="true">
    <param name="scenario" value="$(arg scenario)"/>
    <param name="real_time_factor" value="$(arg real_time_factor)"/>
    <param name="wait_for_subscribers" value="$(arg wait_for_subscribers)"/>
    <param if="$(eval float(arg('duration_s')) > 0)" name="duration_s" value="$(arg duration_s)"/>
    <!-- The recorder subscribes to every topic: wait for all outputs, not only scan. -->
    <rosparam param="wait_for_topics" subst_value="true">$(arg wait_for_topics)</rosparam>
  </node>

  <!-- -a records everything, including the outputs of grid nodes started next to this launch. -->
  <node if="$(arg record)" pkg="rosbag" type="record" name="scenario_recorder"
        args="-a -O $(arg output_dir)/$(arg bag_name).bag"/>
</launch>
