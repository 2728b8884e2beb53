#pragma once

// STL
#include <memory>
#include <string>
#include <vector>

// ROS
#include <ros/ros.h>
#include <sensor_msgs/PointCloud2.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>

// v2x_perception
#include "v2x_perception/core/point_cloud_grid.hpp"

namespace v2x_perception
{
/*!
 * ROS side of the 3D lidar -> grid path: subscribes `points`, looks up the cloud's pose in the
 * grid frame, and publishes `cloud_binary_grid`, `cloud_scan` and `cloud_obstacles`. See README.
 */
class PointCloudGridRos
{
public:
  PointCloudGridRos(ros::NodeHandle nh, ros::NodeHandle private_nh);

private:
  void cloudCallback(const sensor_msgs::PointCloud2::ConstPtr& msg);
  GridGeometry windowAround(double x_m, double y_m) const;

  std::string grid_frame_;
  bool rolling_window_ = true;
  double tf_timeout_s_ = 0.1;
  double tf_tolerance_s_ = 0.01;
  bool publish_scan_ = true;
  bool plane_fit_ = true;
  double ground_height_m_ = 0.0;
  GridGeometry geometry_;
  SyntheticScanParams scan_params_;

  tf2_ros::Buffer tf_buffer_;
  tf2_ros::TransformListener tf_listener_;
  ros::Subscriber sub_;
  ros::Publisher grid_pub_, scan_pub_, obstacles_pub_;
  std::unique_ptr<PointCloudGridBuilder> builder_;
  PointCloudGridBuilder::Cloud cloud_in_grid_;
  std::vector<float> scan_ranges_;
};

}  // namespace v2x_perception
