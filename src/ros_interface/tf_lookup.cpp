#include "v2x_perception/ros_interface/tf_lookup.hpp"

// STL
#include <cmath>

// ROS
#include <ros/ros.h>
#include <tf2/exceptions.h>

// v2x_perception
#include "v2x_perception/ros_interface/conversions.hpp"

namespace v2x_perception
{
bool lookupTransformNear(const tf2_ros::Buffer& buffer, const std::string& target, const std::string& source,
                         const ros::Time& stamp, double timeout_s, double tolerance_s,
                         geometry_msgs::TransformStamped& transform, std::string& error)
{
  const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(timeout_s);
  while (true)
  {
    error.clear();
    try
    {
      if (buffer.canTransform(target, source, stamp, &error))
      {
        transform = buffer.lookupTransform(target, source, stamp);
        return true;
      }
      if (buffer.canTransform(target, source, ros::Time(0)))
      {
        transform = buffer.lookupTransform(target, source, ros::Time(0));
        if (std::abs((transform.header.stamp - stamp).toSec()) <= tolerance_s)
          return true;
      }
    }
    catch (const tf2::TransformException& e)
    {
      error = e.what();
    }
    if (ros::WallTime::now() >= deadline || !ros::ok())
      return false;
    ros::WallDuration(0.002).sleep();
  }
}

bool cloudToTarget(const sensor_msgs::PointCloud2& msg, const tf2_ros::Buffer& buffer, const std::string& target,
                   double timeout_s, double tolerance_s, const char* who, geometry_msgs::TransformStamped& transform)
{
  const std::string& frame = msg.header.frame_id;
  const std::string invalid = validateXyzCloud(msg);
  if (!invalid.empty())
  {
    ROS_ERROR_THROTTLE(2.0, "%s: rejecting cloud from '%s': %s", who, frame.c_str(), invalid.c_str());
    return false;
  }
  std::string error;
  if (!lookupTransformNear(buffer, target, frame, msg.header.stamp, timeout_s, tolerance_s, transform, error))
  {
    ROS_WARN_THROTTLE(2.0, "%s: dropping cloud at %.3f: no transform %s -> %s (%s)", who, msg.header.stamp.toSec(),
                      frame.c_str(), target.c_str(), error.c_str());
    return false;
  }
  const auto& t = transform.transform.translation;
  const auto& q = transform.transform.rotation;
  if (!std::isfinite(t.x) || !std::isfinite(t.y) || !std::isfinite(t.z) || !std::isfinite(q.x) ||
      !std::isfinite(q.y) || !std::isfinite(q.z) || !std::isfinite(q.w))
  {
    ROS_WARN_THROTTLE(2.0, "%s: dropping cloud: non-finite transform %s -> %s", who, frame.c_str(), target.c_str());
    return false;
  }
  return true;
}

}  // namespace v2x_perception
