#include "v2x_perception/ros_interface/tf_lookup.hpp"

// STL
#include <cmath>

// ROS
#include <ros/ros.h>
#include <tf2/exceptions.h>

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

}  // namespace v2x_perception
