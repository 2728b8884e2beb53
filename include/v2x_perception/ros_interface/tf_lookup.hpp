#pragma once

// STL
#include <string>

// ROS
#include <geometry_msgs/TransformStamped.h>
#include <ros/time.h>
#include <tf2_ros/buffer.h>

namespace v2x_perception
{
/*!
 * target <- source at stamp, waiting at most timeout_s of wall time (with simulated time a
 * stalled clock must not block a callback forever). The latest transform is accepted when it is
 * at most tolerance_s from the stamp: drivers and bag converters stamp tf and sensor data from
 * different clocks, often a few ns or ms apart.
 * @return false, with the reason in error, if no such transform arrived in time.
 */
bool lookupTransformNear(const tf2_ros::Buffer& buffer, const std::string& target, const std::string& source,
                         const ros::Time& stamp, double timeout_s, double tolerance_s,
                         geometry_msgs::TransformStamped& transform, std::string& error);

}  // namespace v2x_perception
