#pragma once

// STL
#include <memory>
#include <string>

// ROS
#include <nav_msgs/OccupancyGrid.h>
#include <ros/ros.h>
#include <sensor_msgs/LaserScan.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>

// v2x_perception
#include "v2x_perception/core/dynamic_occupancy_grid.hpp"
#include "v2x_perception/core/scan_integrator.hpp"
#include "v2x_perception/DynamicGridConfig.h"
#include "v2x_perception/ros_interface/input_diagnostics.hpp"
#include "v2x_perception/ros_interface/occupancy_grid_updates.hpp"
#include "v2x_perception/ros_interface/reconfigurable.hpp"

namespace v2x_perception
{
/*!
 * ROS side of the dynamic occupancy grid: reads parameters, looks up the laser pose in tf,
 * feeds scans to the core and publishes the layers. See README "dynamic_grid" for the API.
 */
class DynamicGridRos
{
public:
  DynamicGridRos(ros::NodeHandle nh, ros::NodeHandle private_nh);

private:
  void scanCallback(const sensor_msgs::LaserScan::ConstPtr& msg);
  void staticMapCallback(const nav_msgs::OccupancyGrid::ConstPtr& msg);
  bool lookupSensorPose(const sensor_msgs::LaserScan& msg, Pose2D& pose, bool& mirrored);
  void recentre(const Pose2D& pose);
  void reconfigure(const ros::NodeHandle& pnh, const DynamicGridConfig& config);
  void publish(const ros::Time& stamp);

  ros::NodeHandle nh_;
  std::string grid_frame_;
  bool rolling_window_ = false;
  double rolling_window_shift_m_ = 1.0;
  double tf_timeout_s_ = 0.1;
  double tf_tolerance_s_ = 0.01;
  ros::Duration publish_period_;
  ros::Time last_publish_;
  ros::Time last_stamp_;

  tf2_ros::Buffer tf_buffer_;
  tf2_ros::TransformListener tf_listener_;
  InputDiagnostics diagnostics_;
  ros::Subscriber scan_sub_, static_map_sub_;
  OccupancyGridPublisher prob_pub_, static_pub_, dynamic_pub_, binary_pub_;

  std::unique_ptr<DynamicOccupancyGrid> grid_;
  std::unique_ptr<ScanIntegrator> integrator_;
  std::unique_ptr<Reconfigurable<DynamicGridConfig>> reconfigure_;
  size_t scans_integrated_ = 0;
};

}  // namespace v2x_perception
