#include "v2x_perception/ros_interface/occupancy_bands_ros.hpp"

namespace v2x_perception
{
OccupancyBandsRos::OccupancyBandsRos(ros::NodeHandle nh, ros::NodeHandle private_nh)
  : bands_(private_nh.param("free_as_unknown", false))
{
  pub_ = nh.advertise<nav_msgs::OccupancyGrid>("banded_grid", 1, true);
  sub_ = nh.subscribe("input_grid", 2, &OccupancyBandsRos::gridCallback, this);
}

void OccupancyBandsRos::gridCallback(const nav_msgs::OccupancyGrid::ConstPtr& msg)
{
  const size_t expected = static_cast<size_t>(msg->info.width) * msg->info.height;
  if (msg->data.size() != expected)
  {
    ROS_ERROR_THROTTLE(5.0, "input_grid rejected: %zu cells for %ux%u (expected %zu)", msg->data.size(),
                       msg->info.width, msg->info.height, expected);
    return;
  }
  nav_msgs::OccupancyGrid out;
  out.header = msg->header;
  out.info = msg->info;
  out.data.resize(expected);
  for (size_t i = 0; i < expected; ++i)
    out.data[i] = bands_.quantizePercent(msg->data[i]);
  pub_.publish(out);
}

}  // namespace v2x_perception
