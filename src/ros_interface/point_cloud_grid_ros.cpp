#include "v2x_perception/ros_interface/point_cloud_grid_ros.hpp"

// STL
#include <cmath>
#include <stdexcept>

// ROS
#include <nav_msgs/OccupancyGrid.h>
#include <pcl_conversions/pcl_conversions.h>
#include <sensor_msgs/LaserScan.h>
#include <tf2_eigen/tf2_eigen.h>

// v2x_perception
#include "v2x_perception/ros_interface/conversions.hpp"
#include "v2x_perception/ros_interface/grid_params.hpp"
#include "v2x_perception/ros_interface/tf_lookup.hpp"

namespace v2x_perception
{
PointCloudGridRos::PointCloudGridRos(ros::NodeHandle nh, ros::NodeHandle pnh)
  : tf_buffer_(ros::Duration(30.0)), tf_listener_(tf_buffer_, nh, true, ros::TransportHints().tcpNoDelay())
{
  grid_frame_ = pnh.param<std::string>("grid_frame", "map");
  rolling_window_ = pnh.param("rolling_window", true);
  tf_timeout_s_ = pnh.param("tf_timeout_s", 0.1);
  tf_tolerance_s_ = pnh.param("tf_tolerance_s", 0.01);
  publish_scan_ = pnh.param("publish_scan", true);

  geometry_ = readGridGeometry(pnh, "point_cloud_grid");

  PointCloudGridParams p;
  const std::string ground = pnh.param<std::string>("ground_removal", "plane_fit");
  if (ground == "plane_fit")
    p.ground_removal = GroundRemoval::kPlaneFit;
  else if (ground == "height_band")
    p.ground_removal = GroundRemoval::kHeightBand;
  else
    throw std::invalid_argument("point_cloud_grid: ground_removal must be plane_fit or height_band, not '" +
                                ground + "'");
  p.ground_height_m = pnh.param("ground_height_m", p.ground_height_m);
  p.ground_tolerance_m = pnh.param("ground_tolerance_m", p.ground_tolerance_m);
  p.plane_search_band_m = pnh.param("plane_search_band_m", p.plane_search_band_m);
  p.plane_max_tilt_deg = pnh.param("plane_max_tilt_deg", p.plane_max_tilt_deg);
  p.plane_max_iterations = pnh.param("plane_max_iterations", p.plane_max_iterations);
  p.min_obstacle_height_m = pnh.param("min_obstacle_height_m", p.min_obstacle_height_m);
  p.max_obstacle_height_m = pnh.param("max_obstacle_height_m", p.max_obstacle_height_m);
  p.voxel_leaf_m = pnh.param("voxel_leaf_m", p.voxel_leaf_m);
  p.max_range_m = pnh.param("max_range_m", p.max_range_m);
  p.min_points_per_cell = pnh.param("min_points_per_cell", p.min_points_per_cell);
  p.trace_free_space = pnh.param("trace_free_space", p.trace_free_space);
  p.free_space_bin_deg = pnh.param("free_space_bin_deg", p.free_space_bin_deg);

  scan_params_.angle_min_rad = pnh.param("scan_angle_min_rad", scan_params_.angle_min_rad);
  scan_params_.angle_increment_rad = pnh.param("scan_angle_increment_rad", scan_params_.angle_increment_rad);
  scan_params_.angle_max_rad = pnh.param("scan_angle_max_rad", M_PI - scan_params_.angle_increment_rad);
  scan_params_.range_min_m = pnh.param("scan_range_min_m", scan_params_.range_min_m);
  scan_params_.range_max_m = pnh.param("scan_range_max_m", p.max_range_m);
  const std::string scan_invalid = scan_params_.validate();
  if (!scan_invalid.empty())
    throw std::invalid_argument("point_cloud_grid: " + scan_invalid);

  plane_fit_ = p.ground_removal == GroundRemoval::kPlaneFit;
  ground_height_m_ = p.ground_height_m;
  builder_ = std::make_unique<PointCloudGridBuilder>(geometry_, p);

  grid_pub_ = nh.advertise<nav_msgs::OccupancyGrid>("cloud_binary_grid", 1);
  scan_pub_ = nh.advertise<sensor_msgs::LaserScan>("cloud_scan", 5);
  obstacles_pub_ = nh.advertise<sensor_msgs::PointCloud2>("cloud_obstacles", 1);
  sub_ = nh.subscribe("points", 2, &PointCloudGridRos::cloudCallback, this);
  ROS_INFO("point_cloud_grid: %dx%d cells at %.3f m in '%s'%s, ground removal %s", geometry_.width,
           geometry_.height, geometry_.resolution_m, grid_frame_.c_str(), rolling_window_ ? " (rolling window)" : "",
           ground.c_str());
}

GridGeometry PointCloudGridRos::windowAround(double x_m, double y_m) const
{
  // Snapped to whole cells, so a static world keeps its cells while the window moves.
  GridGeometry g = geometry_;
  const double r = g.resolution_m;
  g.origin_x_m = std::round((x_m - 0.5 * g.width * r) / r) * r;
  g.origin_y_m = std::round((y_m - 0.5 * g.height * r) / r) * r;
  return g;
}

void PointCloudGridRos::cloudCallback(const sensor_msgs::PointCloud2::ConstPtr& msg)
{
  geometry_msgs::TransformStamped t;
  if (!cloudToTarget(*msg, tf_buffer_, grid_frame_, tf_timeout_s_, tf_tolerance_s_, "point_cloud_grid", t))
    return;
  const Eigen::Affine3f sensor_in_grid(tf2::transformToEigen(t.transform).matrix().cast<float>());
  const Eigen::Vector3f origin = sensor_in_grid.translation();
  if (rolling_window_)
    builder_->setGeometry(windowAround(origin.x(), origin.y()));
  toPclCloud(*msg, t.transform, cloud_in_grid_);
  const PointCloudGridStats& stats = builder_->build(cloud_in_grid_, origin);
  if (stats.input_points > 0 && stats.invalid_points == stats.input_points)
    ROS_WARN_THROTTLE(5.0, "point_cloud_grid: every point of the cloud from '%s' is NaN/inf or out of range",
                      msg->header.frame_id.c_str());
  if (plane_fit_ && !stats.plane_found && stats.input_points > stats.invalid_points)
    ROS_WARN_THROTTLE(10.0, "point_cloud_grid: no ground plane near ground_height_m %.2f m; using the height band",
                      ground_height_m_);

  if (grid_pub_.getNumSubscribers() > 0)
  {
    nav_msgs::OccupancyGridPtr grid(new nav_msgs::OccupancyGrid);
    grid->header.stamp = msg->header.stamp;
    grid->header.frame_id = grid_frame_;
    toMapMetaData(builder_->geometry(), grid->info);
    grid->info.map_load_time = msg->header.stamp;
    grid->data = builder_->binary();
    grid_pub_.publish(grid);
  }
  if (publish_scan_ && scan_pub_.getNumSubscribers() > 0)
  {
    builder_->syntheticScan(scan_params_, sensor_in_grid.inverse(), scan_ranges_);
    sensor_msgs::LaserScanPtr scan(new sensor_msgs::LaserScan);
    scan->header = msg->header;
    scan->angle_min = static_cast<float>(scan_params_.angle_min_rad);
    scan->angle_increment = static_cast<float>(scan_params_.angle_increment_rad);
    scan->angle_max = static_cast<float>(scan_params_.angle_min_rad +
                                         (scan_ranges_.size() - 1) * scan_params_.angle_increment_rad);
    scan->range_min = static_cast<float>(scan_params_.range_min_m);
    scan->range_max = static_cast<float>(scan_params_.range_max_m);
    scan->ranges = scan_ranges_;
    scan_pub_.publish(scan);
  }
  if (obstacles_pub_.getNumSubscribers() > 0)
  {
    sensor_msgs::PointCloud2Ptr out(new sensor_msgs::PointCloud2);
    pcl::toROSMsg(builder_->obstacles(), *out);
    out->header.stamp = msg->header.stamp;
    out->header.frame_id = grid_frame_;
    obstacles_pub_.publish(out);
  }
}

}  // namespace v2x_perception
