<!-- Binary Gmapping-style grid (map) -> the paper's probabilistic grid (prob_map).
     Example: roslaunch v2x_perception binary_grid_conversion.launch map:=/map
     In one manager with the dynamic grid (zero-copy): see demo.launch (binary_grid -> prob_map). -->
<launch>
  <arg name="map" default="map"/>
  <arg name="manager" default="v2x_manager"/>
  <arg name="start_manager" default="true"/>
  <arg name="config" default="$(find v2x_perception)/config/binary_grid_conversion.yaml"/>

  <node if="$(arg start_manager)" pkg="nodelet" type="nodelet" name="$(arg manager)" args="manager"
        output="screen"/>
  <node pkg="nodelet" type="nodelet" name="binary_grid_conversion"
        args="load v2x_perception/BinaryGridConversionNodelet $(arg manager)" output="screen">
    <rosparam command="load" file="$(arg config)"/>
    <remap from="map" to="$(arg map)"/>
  </node>
</launch>
