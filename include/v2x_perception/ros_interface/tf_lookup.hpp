#pragma once

// STL
#include <string>

// ROS
#include <geometry_msgs/TransformStamped.h>
#include <sensor_msgs/PointCloud2.h>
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

/*!
 * The checks every cloud consumer makes: the cloud has float32 x/y/z and consistent sizes, and a
 * finite transform target <- its frame arrives in time. Says why a cloud is dropped (throttled
 * error or warning, prefixed with `who`).
 */
bool cloudToTarget(const sensor_msgs::PointCloud2& msg, const tf2_ros::Buffer& buffer, const std::string& target,
                   double timeout_s, double tolerance_s, const char* who, geometry_msgs::TransformStamped& transform);

}  // namespace v2x_perception
