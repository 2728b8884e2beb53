#pragma once

// ROS
#include <nav_msgs/OccupancyGrid.h>
#include <ros/ros.h>

// v2x_perception
#include "v2x_perception/core/probability_bands.hpp"

namespace v2x_perception
{
/*!
 * Re-quantizes a probability grid given in percent (nav_msgs/OccupancyGrid: 0..100, -1 unknown)
 * into the paper's Table 1 bands.
 *
 * Subscribes `input_grid`, publishes `banded_grid` (latched). Parameter `~free_as_unknown`.
 */
class OccupancyBandsRos
{
public:
  OccupancyBandsRos(ros::NodeHandle nh, ros::NodeHandle private_nh);

private:
  void gridCallback(const nav_msgs::OccupancyGrid::ConstPtr& msg);

  ros::Subscriber sub_;
  ros::Publisher pub_;
  ProbabilityBands bands_;
};

}  // namespace v2x_perception
