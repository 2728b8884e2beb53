#include "v2x_perception/ros_interface/conversions.hpp"

// STL
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

// ROS
#include <pcl/common/transforms.h>
#include <pcl_conversions/pcl_conversions.h>
#include <tf2/LinearMath/Matrix3x3.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2/LinearMath/Quaternion.h>

namespace v2x_perception
{
LaserScanView toScanView(const sensor_msgs::LaserScan& msg)
{
  LaserScanView v;
  v.angle_min = msg.angle_min;
  v.angle_max = msg.angle_max;
  v.angle_increment = msg.angle_increment;
  v.range_min = msg.range_min;
  v.range_max = msg.range_max;
  v.ranges = msg.ranges.data();
  v.count = msg.ranges.size();
  v.stamp_s = msg.header.stamp.toSec();
  return v;
}

bool toSensorPose(const geometry_msgs::Transform& t, Pose2D& pose, bool& mirrored)
{
  const tf2::Quaternion q(t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w);
  if (!std::isfinite(t.translation.x) || !std::isfinite(t.translation.y) || !std::isfinite(q.length()) ||
      q.length2() < 1e-12)
    return false;
  const tf2::Matrix3x3 r(q.normalized());
  pose.x = t.translation.x;
  pose.y = t.translation.y;
  // Direction of the laser's x axis projected on the grid plane.
  pose.yaw = std::atan2(r[1][0], r[0][0]);
  mirrored = r[2][2] < 0.0;
  return true;
}

void toMapMetaData(const GridGeometry& g, nav_msgs::MapMetaData& info)
{
  info.resolution = static_cast<float>(g.resolution_m);
  info.width = static_cast<uint32_t>(g.width);
  info.height = static_cast<uint32_t>(g.height);
  info.origin.position.x = g.origin_x_m;
  info.origin.position.y = g.origin_y_m;
  info.origin.position.z = 0.0;
  info.origin.orientation.x = info.origin.orientation.y = info.origin.orientation.z = 0.0;
  info.origin.orientation.w = 1.0;
}

std::string fromMapMetaData(const nav_msgs::OccupancyGrid& msg, GridGeometry& g)
{
  std::ostringstream err;
  const auto& info = msg.info;
  const size_t expected = static_cast<size_t>(info.width) * info.height;
  const auto& o = info.origin.orientation;
  if (!(info.resolution > 0.0f) || !std::isfinite(info.resolution))
    err << "resolution " << info.resolution << " is not positive";
  else if (info.width == 0 || info.height == 0)
    err << "empty grid (" << info.width << "x" << info.height << ")";
  else if (info.width > static_cast<uint32_t>(std::numeric_limits<int>::max()) ||
           info.height > static_cast<uint32_t>(std::numeric_limits<int>::max()))
    err << "grid of " << info.width << "x" << info.height << " cells is too large";
  else if (msg.data.size() != expected)
    err << msg.data.size() << " cells for " << info.width << "x" << info.height << " (expected " << expected << ")";
  else if (std::abs(o.x) > 1e-6 || std::abs(o.y) > 1e-6 || std::abs(o.z) > 1e-6)
    err << "rotated grid origins are not supported";
  else if (!std::isfinite(info.origin.position.x) || !std::isfinite(info.origin.position.y))
    err << "non-finite origin";
  if (!err.str().empty())
    return err.str();
  g.resolution_m = info.resolution;
  g.width = static_cast<int>(info.width);
  g.height = static_cast<int>(info.height);
  g.origin_x_m = info.origin.position.x;
  g.origin_y_m = info.origin.position.y;
  return "";
}

std::string validateXyzCloud(const sensor_msgs::PointCloud2& msg)
{
  std::ostringstream err;
  for (const char* name : { "x", "y", "z" })
  {
    bool found = false;
    for (const auto& f : msg.fields)
    {
      if (f.name != name)
        continue;
      found = true;
      if (f.datatype != sensor_msgs::PointField::FLOAT32 || f.count != 1)
        err << "field '" << name << "' is not a single float32; ";
      else if (static_cast<uint64_t>(f.offset) + 4 > msg.point_step)  // 64 bit: an offset near 2^32 must not wrap
        err << "field '" << name << "' lies outside point_step " << msg.point_step << "; ";
    }
    if (!found)
      err << "no field '" << name << "'; ";
  }
  if (msg.is_bigendian)
    err << "big-endian clouds are not supported; ";
  if (static_cast<uint64_t>(msg.point_step) * msg.width > msg.row_step)
    err << "row_step " << msg.row_step << " < point_step " << msg.point_step << " x width " << msg.width << "; ";
  if (static_cast<uint64_t>(msg.row_step) * msg.height != msg.data.size())
    err << msg.data.size() << " data bytes for row_step " << msg.row_step << " x height " << msg.height << "; ";
  std::string s = err.str();
  if (s.size() >= 2)
    s.resize(s.size() - 2);
  return s;
}

void toPclCloud(const sensor_msgs::PointCloud2& msg, const geometry_msgs::Transform& transform,
                pcl::PointCloud<pcl::PointXYZ>& cloud)
{
  pcl::PointCloud<pcl::PointXYZ> raw;
  // pcl 1.13's fromPCLPointCloud2 takes &cloud[0] of an empty cloud (UBSan: reference binding
  // to null): an empty cloud is converted here.
  if (static_cast<uint64_t>(msg.width) * msg.height == 0)
  {
    cloud.clear();
    cloud.header.frame_id = msg.header.frame_id;
    return;
  }
  pcl::fromROSMsg(msg, raw);
  const Eigen::Affine3f t(tf2::transformToEigen(transform).matrix().cast<float>());
  pcl::transformPointCloud(raw, cloud, t);
}

TrackedObject toTrackedObject(const FusedObject& fo, const Track* lidar_track, bool moving, const GridGeometry& g,
                              double now_s)
{
  const PredictionObject& po = fo.prediction;
  TrackedObject o;
  o.id = fo.id;
  o.state = static_cast<uint8_t>(fo.state);
  if (lidar_track)
  {
    o.age_s = lidar_track->ageS(now_s);
    o.hits = static_cast<uint32_t>(lidar_track->hits);
  }
  o.position.x = fo.position_m.x();
  o.position.y = fo.position_m.y();
  o.velocity.x = po.velocity_mps.x();
  o.velocity.y = po.velocity_mps.y();
  for (int r = 0; r < 2; ++r)
    for (int c = 0; c < 2; ++c)
    {
      o.position_covariance[2 * r + c] = po.position_covariance_m2(r, c);
      o.velocity_covariance[2 * r + c] = po.velocity_covariance_m2ps2(r, c);
    }
  // Speed and heading with first-order standard deviations (as ConstantVelocityFilter's).
  const Eigen::Vector2d& v = po.velocity_mps;
  const double speed = v.norm();
  o.speed = speed;
  o.heading = speed > 0.0 ? std::atan2(v.y(), v.x()) : 0.0;
  if (speed > 0.0)
  {
    const Eigen::Vector2d u = v / speed, w(-u.y(), u.x());
    o.speed_std = std::sqrt(std::max(0.0, u.dot(po.velocity_covariance_m2ps2 * u)));
    o.heading_std = std::sqrt(std::max(0.0, w.dot(po.velocity_covariance_m2ps2 * w))) / speed;
  }
  else
  {
    o.speed_std = std::sqrt(std::max(0.0, po.velocity_covariance_m2ps2.trace() / 2.0));
    o.heading_std = std::numeric_limits<double>::infinity();
  }
  o.moving = moving;
  o.source = fo.source;
  o.v2x_source_ids = fo.v2x_source_ids;
  o.classification = static_cast<uint8_t>(fo.classification);
  o.dimensions.x = fo.length_m;
  o.dimensions.y = fo.width_m;
  o.yaw = fo.yaw_rad;
  for (const FootprintCell& c : po.cells)
  {
    geometry_msgs::Point p;
    p.x = g.centreX(c.x);
    p.y = g.centreY(c.y);
    o.footprint_cells.push_back(p);
    o.footprint_probabilities.push_back(c.probability);
  }
  return o;
}

void appendTrackMarkers(const std_msgs::Header& header, const FusedObject& fo, const TrackedObject& o,
                        visualization_msgs::MarkerArray& markers)
{
  visualization_msgs::Marker m;
  m.header = header;
  m.ns = "tracked_objects";
  m.id = static_cast<int>(fo.id & 0x7FFFFFFF) * 2 + (fo.source == kSourceV2X ? 1 : 0);
  m.type = visualization_msgs::Marker::ARROW;
  m.action = visualization_msgs::Marker::ADD;
  m.pose.orientation.w = 1.0;
  geometry_msgs::Point a = o.position, b = o.position;
  // Arrow: where the object is predicted to be in 1 s (at least 0.1 m long to stay visible).
  const double len = std::max(o.speed, 0.1);
  b.x += len * std::cos(o.heading);
  b.y += len * std::sin(o.heading);
  m.points = { a, b };
  m.scale.x = 0.05;
  m.scale.y = 0.1;
  m.scale.z = 0.1;
  m.color.a = 1.0f;
  m.color.r = o.moving ? 1.0f : 0.2f;
  m.color.g = o.moving ? 0.4f : 0.8f;
  m.color.b = 0.1f;
  markers.markers.push_back(m);
  visualization_msgs::Marker text = m;
  text.ns = "tracked_objects_ids";
  text.type = visualization_msgs::Marker::TEXT_VIEW_FACING;
  text.points.clear();
  text.pose.position = a;
  text.pose.position.z = 0.5;
  text.scale.z = 0.2;
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%s%u: %.2f m/s", fo.source & kSourceV2X ? "V2X " : "", fo.id & 0x7FFFFFFF,
                o.speed);
  text.text = buf;
  markers.markers.push_back(text);
}

}  // namespace v2x_perception
