#pragma once

// STL
#include <memory>

// Eigen
#include <Eigen/Geometry>
#include <string>
#include <vector>

// ROS
#include <nav_msgs/OccupancyGrid.h>
#include <ros/ros.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>

// v2x_perception
#include "v2x_perception/core/occupancy_prediction_pipeline.hpp"
#include "v2x_perception/ros_interface/input_diagnostics.hpp"
#include "v2x_perception/ros_interface/occupancy_grid_updates.hpp"
#include "v2x_perception/ros_interface/reconfigurable.hpp"
#include "v2x_perception/OccupancyPredictionConfig.h"
#include "v2x_perception/V2XObjectList.h"

namespace v2x_perception
{
/*!
 * Occupancy prediction (issues 6, 15) on the DynamicGridNodelet's outputs and the RSU's objects:
 * the ROS side of OccupancyPredictionPipeline (messages, parameters, tf, the static layer).
 *
 * Subscribes `dynamic_grid` and the static layer `~static_grid_topic` (nav_msgs/OccupancyGrid in
 * Table 1 bands; a static grid of another geometry or frame, e.g. the converted Gmapping map, is
 * resampled onto the dynamic grid via tf), and `rsu/objects` (V2XObjectList, any frame, via tf
 * at the list's stamp). Every `~update_period_s` of grid time it extracts the dynamic objects,
 * tracks them, brings in the V2X objects (V2XObjectFusion: associated ones fused, the others
 * tracks of their own) and predicts the occupancy at 0, `~horizon_step_s`, ..., `~horizon_max_s`.
 * With `~update_on_v2x` a V2X list with news updates the occupancy outputs at once too, at the
 * list's stamp: the lidar tracks moved there by their motion model, so a pedestrian that only
 * the RSU reports does not wait for the next grid update (`tracked_objects` stays at the grid
 * updates).
 * Publishes `tracked_objects` (TrackedObjectArray), `tracked_objects_markers` (MarkerArray),
 * `predicted_occupancy` (PredictedOccupancy), `predicted_grid` (the layer nearest
 * `~display_horizon_s`) and `v2x_grid` (the V2X-only objects at horizon 0).
 *
 * Band values are read back as the centre of their band (ProbabilityBands::centre()).
 */
class OccupancyPredictionRos
{
public:
  /*! @throw std::invalid_argument on an invalid parameter (its name in the message). */
  OccupancyPredictionRos(ros::NodeHandle nh, ros::NodeHandle private_nh);

private:
  void staticCallback(const nav_msgs::OccupancyGrid::ConstPtr& msg);
  void dynamicCallback(const nav_msgs::OccupancyGrid::ConstPtr& grid);
  void dynamicUpdateCallback(const map_msgs::OccupancyGridUpdate::ConstPtr& msg);
  void staticUpdateCallback(const map_msgs::OccupancyGridUpdate::ConstPtr& msg);
  void processDynamic(const nav_msgs::OccupancyGrid& grid);
  void reconfigure(const ros::NodeHandle& pnh, const OccupancyPredictionConfig& config);
  void v2xCallback(const V2XObjectList::ConstPtr& msg);
  /*! The static layer on the dynamic grid `g` (frame `frame`) at `stamp`, into static_p_. */
  void updateStaticLayer(const GridGeometry& g, const std::string& frame, const ros::Time& stamp);
  /*! The outputs of the pipeline's last update at `header.stamp` on the grid `info`;
   * `tracked_objects` only for a grid update. */
  void publishUpdate(const std_msgs::Header& header, const nav_msgs::MapMetaData& info);
  void publishTracks(const std_msgs::Header& header, const OccupancyPredictionPipeline::Update& update);

  ros::Subscriber dynamic_sub_, static_sub_, v2x_sub_, dynamic_updates_sub_, static_updates_sub_;
  ros::Publisher tracks_pub_, markers_pub_, prediction_pub_;
  OccupancyGridPublisher grid_pub_, v2x_grid_pub_;
  OccupancyGridAssembler dynamic_assembler_, static_assembler_;
  tf2_ros::Buffer tf_buffer_;
  std::unique_ptr<tf2_ros::TransformListener> tf_listener_;

  OccupancyPredictionPipeline pipeline_;
  InputDiagnostics diagnostics_;
  std::unique_ptr<Reconfigurable<OccupancyPredictionConfig>> reconfigure_;
  nav_msgs::OccupancyGrid::ConstPtr static_grid_;
  //! What static_p_ was computed from: the map, the dynamic grid's geometry, the transform.
  struct StaticCache
  {
    nav_msgs::OccupancyGrid::ConstPtr map;
    GridGeometry geometry;
    Eigen::Isometry2d static_from_grid = Eigen::Isometry2d::Identity();
  } static_cache_;
  std::string grid_frame_;           //!< frame of the last dynamic_grid
  double tf_timeout_s_ = 0.05;

  double display_horizon_s_ = 5.0;
  bool update_on_v2x_ = true;
  std::string sensor_frame_ = "base_link";  //!< the lidar's frame ("" = unknown)
  std_msgs::Header grid_header_;     //!< header of the last grid update
  nav_msgs::MapMetaData grid_info_;  //!< its geometry
  size_t display_index_ = 0;
  std::vector<float> static_p_;
  std::vector<int8_t> static_bands_;  //!< the static grid resampled onto the dynamic grid
  std::vector<std::vector<int8_t>> bands_;
  std::vector<int8_t> v2x_bands_;
};

}  // namespace v2x_perception
