<!-- Validation of the occupancy prediction (issue 6): two more OccupancyPredictionNodelets in the
     demo's manager, on the same dynamic_grid, predicting the dynamic (pedestrian) occupancy alone:
     use_static_layer is false, so the static layer is unknown and
     a layer holds only what the objects contribute (band of P_d >= 0.1, else -1).
       /prediction_eval/tracked/prediction      mode tracked (this model)
       /prediction_eval/paper_exact/prediction  mode paper_exact (the paper's known V and direction)
     Each publishes predicted_occupancy and tracked_objects in its namespace
     (/prediction_eval/<mode>/predicted_occupancy). With record_bag, they are recorded there with
     /ground_truth and /dynamic_grid (the simulator must wait for that recorder on ground_truth).
     demo.launch includes this file; prediction_report scores the recording against the truth. -->
<launch>
  <arg name="manager" default="v2x_manager"/>
  <arg name="dynamic_grid" default="/dynamic_grid"/>
  <!-- Bag to record the predictions, tracks, ground truth and dynamic grid to; "" = none. The
       predictions are 31 full layers (6 MB each at 640 x 320 cells, 10 per second at 2x real
       time): a 2 GB record buffer (not the default 256 MB) keeps a loaded machine from dropping
       messages; prediction_report counts any gaps. -->
  <arg name="record_bag" default=""/>

  <group ns="prediction_eval/tracked">
    <node pkg="nodelet" type="nodelet" name="prediction"
          args="load v2x_perception/OccupancyPredictionNodelet /$(arg manager)" output="screen">
      <rosparam command="load" file="$(find v2x_perception)/config/occupancy_prediction.yaml"/>
      <param name="mode" value="tracked"/>
      <remap from="dynamic_grid" to="$(arg dynamic_grid)"/>
      <param name="use_static_layer" value="false"/>
    </node>
  </group>
  <group ns="prediction_eval/paper_exact">
    <node pkg="nodelet" type="nodelet" name="prediction"
          args="load v2x_perception/OccupancyPredictionNodelet /$(arg manager)" output="screen">
      <rosparam command="load" file="$(find v2x_perception)/config/occupancy_prediction.yaml"/>
      <param name="mode" value="paper_exact"/>
      <remap from="dynamic_grid" to="$(arg dynamic_grid)"/>
      <param name="use_static_layer" value="false"/>
    </node>
  </group>
  <node if="$(eval arg('record_bag') != '')" pkg="rosbag" type="record" name="prediction_recorder"
        args="--lz4 -b 2048 -O $(arg record_bag) /ground_truth $(arg dynamic_grid)
              /prediction_eval/tracked/predicted_occupancy /prediction_eval/tracked/tracked_objects
              /prediction_eval/paper_exact/predicted_occupancy /prediction_eval/paper_exact/tracked_objects"/>
</launch>
