#pragma once

// STL
#include <string>

// ROS
#include <ros/node_handle.h>

// v2x_perception
#include "v2x_perception/core/grid_geometry.hpp"

namespace v2x_perception
{
/*!
 * The grid parameters every grid nodelet reads: resolution_m (0.05), width_m and height_m
 * (40 x 40), origin_x_m / origin_y_m (lower-left corner; default: centred on the frame origin).
 * @throws std::invalid_argument naming `who` if a size is not positive.
 */
GridGeometry readGridGeometry(const ros::NodeHandle& pnh, const std::string& who);

/*!
 * A private parameter's value (or `fallback`), written back to the parameter server, so that
 * `rosparam get` and dynamic_reconfigure (which starts from the server's values) see what the
 * nodelet uses, its C++ defaults included.
 */
template <class T>
T declared(const ros::NodeHandle& pnh, const std::string& name, const T& fallback)
{
  T value;
  if (!pnh.getParam(name, value))
    value = fallback;
  pnh.setParam(name, value);
  return value;
}


}  // namespace v2x_perception
