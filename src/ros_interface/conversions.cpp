#include "v2x_perception/ros_interface/conversions.hpp"

// STL
#include <cmath>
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

}  // namespace v2x_perception
