#include "v2x_perception/ros_interface/dynamic_grid_ros.hpp"

// STL
#include <cmath>
#include <stdexcept>
#include <vector>

// v2x_perception
#include "v2x_perception/ros_interface/conversions.hpp"
#include "v2x_perception/ros_interface/grid_params.hpp"
#include "v2x_perception/ros_interface/tf_lookup.hpp"

namespace v2x_perception
{
namespace
{
// Both readers write every value back (declared): dynamic_reconfigure starts from them.
DynamicGridParams gridParams(const ros::NodeHandle& pnh)
{
  DynamicGridParams p;
  p.static_hit_probability = declared(pnh, "static_hit_probability", p.static_hit_probability);
  p.static_miss_probability = declared(pnh, "static_miss_probability", p.static_miss_probability);
  p.static_slow_hit_probability = declared(pnh, "static_slow_hit_probability", p.static_slow_hit_probability);
  p.static_min_probability = declared(pnh, "static_min_probability", p.static_min_probability);
  p.static_max_probability = declared(pnh, "static_max_probability", p.static_max_probability);
  p.static_free_threshold = declared(pnh, "static_free_threshold", p.static_free_threshold);
  p.dynamic_hit_probability = declared(pnh, "dynamic_hit_probability", p.dynamic_hit_probability);
  p.dynamic_free_factor = declared(pnh, "dynamic_free_factor", p.dynamic_free_factor);
  p.dynamic_decay_time_s = declared(pnh, "dynamic_decay_time_s", p.dynamic_decay_time_s);
  p.dynamic_keep_threshold = declared(pnh, "dynamic_keep_threshold", p.dynamic_keep_threshold);
  p.static_neighbourhood_cells = declared(pnh, "static_neighbourhood_cells", p.static_neighbourhood_cells);
  p.dropout_hold_s = declared(pnh, "dropout_hold_s", p.dropout_hold_s);
  p.dynamic_min_probability = declared(pnh, "dynamic_min_probability", p.dynamic_min_probability);
  p.binary_occupied_threshold = declared(pnh, "binary_occupied_threshold", p.binary_occupied_threshold);
  p.free_as_unknown = declared(pnh, "free_as_unknown", p.free_as_unknown);
  return p;
}

ScanIntegratorParams integratorParams(const ros::NodeHandle& pnh)
{
  ScanIntegratorParams sp;
  sp.no_return_clear_range_m = declared(pnh, "no_return_clear_range_m", sp.no_return_clear_range_m);
  sp.max_hit_range_m = declared(pnh, "max_hit_range_m", sp.max_hit_range_m);
  sp.zero_range_is_no_return = declared(pnh, "zero_range_is_no_return", sp.zero_range_is_no_return);
  sp.structure_by_segment = declared(pnh, "structure_by_segment", sp.structure_by_segment);
  sp.isolated_echoes_static = declared(pnh, "isolated_echoes_static", sp.isolated_echoes_static);
  sp.clear_between_beams = declared(pnh, "clear_between_beams", sp.clear_between_beams);
  return sp;
}

InputDiagnostics::Thresholds scanDiagnosticDefaults()
{
  InputDiagnostics::Thresholds t;
  t.max_processing_ms = 10.0;  // half a 50 Hz scanner's period
  t.no_input_error_s = 5.0;
  return t;
}
}  // namespace

DynamicGridRos::DynamicGridRos(ros::NodeHandle nh, ros::NodeHandle pnh)
  : nh_(nh)
  , tf_buffer_(ros::Duration(30.0))
  , tf_listener_(tf_buffer_, nh, true, ros::TransportHints().tcpNoDelay())
  , diagnostics_(nh, pnh, "scan", scanDiagnosticDefaults())
{
  grid_frame_ = pnh.param<std::string>("grid_frame", "map");
  rolling_window_ = pnh.param("rolling_window", false);
  rolling_window_shift_m_ = pnh.param("rolling_window_shift_m", 1.0);
  tf_timeout_s_ = pnh.param("tf_timeout_s", 0.1);
  tf_tolerance_s_ = pnh.param("tf_tolerance_s", 0.01);
  publish_period_ = ros::Duration(std::max(0.0, declared(pnh, "publish_period_s", 0.0)));

  const GridGeometry g = readGridGeometry(pnh, "dynamic_grid");

  const DynamicGridParams p = gridParams(pnh);
  const ScanIntegratorParams sp = integratorParams(pnh);

  // Invalid parameters stop the nodelet here with the offending name (fail loudly, once).
  grid_ = std::make_unique<DynamicOccupancyGrid>(g, p);
  integrator_ = std::make_unique<ScanIntegrator>(sp);

  const double full_grid_period_s = pnh.param("full_grid_period_s", 0.0);
  const int band_rows = pnh.param("update_band_rows", 0);  // (< 0 taken for 0 by the publisher)
  prob_pub_ = OccupancyGridPublisher(nh, "prob_grid", full_grid_period_s, 1, band_rows);
  static_pub_ = OccupancyGridPublisher(nh, "static_grid", full_grid_period_s, 1, band_rows);
  // The prediction runs on every dynamic_grid update: one update per scan, the whole change.
  dynamic_pub_ = OccupancyGridPublisher(nh, "dynamic_grid", full_grid_period_s, 1, 0);
  binary_pub_ = OccupancyGridPublisher(nh, "binary_grid", full_grid_period_s, 1, band_rows);
  // Run-time tuning: the server starts from the values just declared on the parameter server.
  reconfigure_ = std::make_unique<Reconfigurable<DynamicGridConfig>>(
      pnh, "dynamic_grid", [this](const ros::NodeHandle& p, const DynamicGridConfig& c) { reconfigure(p, c); });
  scan_sub_ = nh.subscribe("scan", 10, &DynamicGridRos::scanCallback, this);
  // A prior static map (e.g. static_mapping's static_map, latched) seeds the unobserved cells.
  const std::string static_map_topic = pnh.param<std::string>("static_map_topic", "");
  if (!static_map_topic.empty())
    static_map_sub_ = nh.subscribe(static_map_topic, 1, &DynamicGridRos::staticMapCallback, this);
  ROS_INFO("dynamic_grid: %dx%d cells at %.3f m in '%s'%s, origin (%.2f, %.2f)", g.width, g.height, g.resolution_m,
           grid_frame_.c_str(), rolling_window_ ? " (rolling window)" : "", g.origin_x_m, g.origin_y_m);
}

void DynamicGridRos::reconfigure(const ros::NodeHandle& pnh, const DynamicGridConfig& config)
{
  // The load-time readers on the new values; nothing changes unless all of them are valid.
  const ScanIntegratorParams sp = integratorParams(pnh);
  const std::string invalid = sp.validate();
  if (!invalid.empty())
    throw std::invalid_argument(invalid);
  grid_->setParams(gridParams(pnh));
  integrator_ = std::make_unique<ScanIntegrator>(sp);
  publish_period_ = ros::Duration(std::max(0.0, config.publish_period_s));
}

bool DynamicGridRos::lookupSensorPose(const sensor_msgs::LaserScan& msg, Pose2D& pose, bool& mirrored)
{
  const std::string& laser = msg.header.frame_id;
  geometry_msgs::TransformStamped t;
  std::string error;
  if (!lookupTransformNear(tf_buffer_, grid_frame_, laser, msg.header.stamp, tf_timeout_s_, tf_tolerance_s_, t,
                           error))
  {
    ROS_WARN_THROTTLE(2.0, "dynamic_grid: dropping scan at %.3f: no transform %s -> %s (%s)",
                      msg.header.stamp.toSec(), laser.c_str(), grid_frame_.c_str(), error.c_str());
    return false;
  }
  if (!toSensorPose(t.transform, pose, mirrored))
  {
    ROS_WARN_THROTTLE(2.0, "dynamic_grid: dropping scan: non-finite transform %s -> %s", laser.c_str(),
                      grid_frame_.c_str());
    return false;
  }
  return true;
}

void DynamicGridRos::recentre(const Pose2D& pose)
{
  const GridGeometry& g = grid_->geometry();
  const double cx = g.origin_x_m + 0.5 * g.width * g.resolution_m;
  const double cy = g.origin_y_m + 0.5 * g.height * g.resolution_m;
  if (std::abs(pose.x - cx) < rolling_window_shift_m_ && std::abs(pose.y - cy) < rolling_window_shift_m_ &&
      scans_integrated_ > 0)
    return;
  const int dx = static_cast<int>(std::lround((pose.x - cx) / g.resolution_m));
  const int dy = static_cast<int>(std::lround((pose.y - cy) / g.resolution_m));
  grid_->shiftOrigin(dx, dy);
}

void DynamicGridRos::scanCallback(const sensor_msgs::LaserScan::ConstPtr& msg)
{
  const ros::WallTime started = ros::WallTime::now();
  diagnostics_.received();
  LaserScanView view = toScanView(*msg);
  const std::string invalid = ScanIntegrator::validate(view);
  if (!invalid.empty())
  {
    diagnostics_.rejected(invalid);
    ROS_ERROR_THROTTLE(2.0, "dynamic_grid: rejecting scan from '%s': %s", msg->header.frame_id.c_str(),
                       invalid.c_str());
    return;
  }
  if (!last_stamp_.isZero() && msg->header.stamp + ros::Duration(1.0) < last_stamp_)
    ROS_WARN_THROTTLE(2.0, "dynamic_grid: time jumped back %.3f s (bag loop?); decay restarts from the new time",
                      (last_stamp_ - msg->header.stamp).toSec());
  Pose2D pose;
  bool mirrored = false;
  if (!lookupSensorPose(*msg, pose, mirrored))
  {
    diagnostics_.droppedForTf();
    return;
  }
  if (mirrored)
  {
    view.angle_min = -view.angle_min;
    view.angle_increment = -view.angle_increment;
  }
  if (rolling_window_)
    recentre(pose);
  integrator_->integrate(view, pose, *grid_);
  ++scans_integrated_;
  last_stamp_ = msg->header.stamp;

  if (publish_period_.isZero() || last_publish_.isZero() || msg->header.stamp >= last_publish_ + publish_period_ ||
      msg->header.stamp < last_publish_)
  {
    publish(msg->header.stamp);
    last_publish_ = msg->header.stamp;
    diagnostics_.published();
  }
  diagnostics_.processed((ros::WallTime::now() - started).toSec());
}

void DynamicGridRos::staticMapCallback(const nav_msgs::OccupancyGrid::ConstPtr& msg)
{
  if (msg->header.frame_id != grid_frame_)
  {
    ROS_ERROR_THROTTLE(5.0, "dynamic_grid: ignoring static map in '%s': the grid is in '%s'",
                       msg->header.frame_id.c_str(), grid_frame_.c_str());
    return;
  }
  GridGeometry map;
  const std::string invalid = fromMapMetaData(*msg, map);
  if (!invalid.empty())
  {
    ROS_ERROR_THROTTLE(5.0, "dynamic_grid: ignoring static map: %s", invalid.c_str());
    return;
  }
  const size_t seeded = grid_->seedStatic(map, msg->data.data());
  ROS_INFO("dynamic_grid: seeded %zu unobserved cells from the static map (%ux%u)", seeded, msg->info.width,
           msg->info.height);
}

void DynamicGridRos::publish(const ros::Time& stamp)
{
  std_msgs::Header header;
  header.stamp = stamp;
  header.frame_id = grid_frame_;
  nav_msgs::MapMetaData info;
  toMapMetaData(grid_->geometry(), info);
  info.map_load_time = stamp;
  prob_pub_.publish(header, info, grid_->totalBands());
  static_pub_.publish(header, info, grid_->staticBands());
  dynamic_pub_.publish(header, info, grid_->dynamicBands());
  binary_pub_.publish(header, info, grid_->binary());
}

}  // namespace v2x_perception
