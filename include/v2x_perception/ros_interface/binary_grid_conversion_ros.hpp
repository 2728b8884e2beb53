#pragma once

// STL
#include <memory>

// ROS
#include <nav_msgs/OccupancyGrid.h>
#include <ros/ros.h>

// v2x_perception
#include "v2x_perception/core/binary_grid_converter.hpp"
#include "v2x_perception/BinaryGridConversionConfig.h"
#include "v2x_perception/ros_interface/input_diagnostics.hpp"
#include "v2x_perception/ros_interface/reconfigurable.hpp"

namespace v2x_perception
{
/*!
 * ROS side of the binary-grid conversion: subscribes a Gmapping-style `map`, publishes the
 * probabilistic `prob_map` (Table 1 bands) and optionally `prob_map_percent`. See README.
 */
class BinaryGridConversionRos
{
public:
  BinaryGridConversionRos(ros::NodeHandle nh, ros::NodeHandle private_nh);

private:
  void mapCallback(const nav_msgs::OccupancyGrid::ConstPtr& msg);

  ros::Subscriber sub_;
  ros::Publisher bands_pub_, percent_pub_;
  std::unique_ptr<BinaryGridConverter> converter_;
  bool publish_percent_ = false;
  InputDiagnostics diagnostics_;
  std::unique_ptr<Reconfigurable<BinaryGridConversionConfig>> reconfigure_;
};

}  // namespace v2x_perception
