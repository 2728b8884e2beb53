<library path="lib/libv2x_perception_nodelets">
  <class name="v2x_perception/DynamicGridNodelet"
         type="v2x_perception::DynamicGridNodelet"
         base_class_type="nodelet::Nodelet">
    <description>
      Dynamic probabilistic occupancy grid from sensor_msgs/LaserScan: static + dynamic layers,
      exported in the paper's Table 1 bands and as a Gmapping-style binary grid.
    </description>
  </class>
  <class name="v2x_perception/BinaryGridConversionNodelet"
         type="v2x_perception::BinaryGridConversionNodelet"
         base_class_type="nodelet::Nodelet">
    <description>
      Turns binary Gmapping-style grids (100/0/-1, or the paper's 100/-1) into the paper's
      probabilistic grid: temporal Bayes filter per cell plus a spatial uncertainty kernel.
    </description>
  </class>
  <class name="v2x_perception/OccupancyBandsNodelet"
         type="v2x_perception::OccupancyBandsNodelet"
         base_class_type="nodelet::Nodelet">
    <description>
      Re-quantizes any probability grid (nav_msgs/OccupancyGrid in percent) into the paper's
      Table 1 bands, so rviz shows it in the costmap colours.
    </description>
  </class>
  <class name="v2x_perception/OccupancyPredictionNodelet"
         type="v2x_perception::OccupancyPredictionNodelet"
         base_class_type="nodelet::Nodelet">
    <description>
      Occupancy prediction (issue 6): tracks the dynamic grid's objects (connected components,
      constant-velocity Kalman filter) and predicts the Table 1 occupancy at 0..30 s.
    </description>
  </class>
  <class name="v2x_perception/PointCloudGridNodelet"
         type="v2x_perception::PointCloudGridNodelet"
         base_class_type="nodelet::Nodelet">
    <description>
      3D lidar sensor_msgs/PointCloud2 -> ground removal (RANSAC plane or height band), obstacle
      height band, voxel filter -> Gmapping-style binary grid and a synthetic LaserScan (PCL).
    </description>
  </class>
  <class name="v2x_perception/StaticMappingNodelet"
         type="v2x_perception::StaticMappingNodelet"
         base_class_type="nodelet::Nodelet">
    <description>
      Static environment map from depth point clouds (OctoMap): 2D binary grid, occupied voxels
      coloured by the Table 1 bands, voxel-filtered point cloud map; save/load by service.
    </description>
  </class>
</library>
