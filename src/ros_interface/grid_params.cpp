#include "v2x_perception/ros_interface/grid_params.hpp"

// STL
#include <cmath>
#include <stdexcept>

namespace v2x_perception
{
GridGeometry readGridGeometry(const ros::NodeHandle& pnh, const std::string& who)
{
  GridGeometry g;
  g.resolution_m = pnh.param("resolution_m", 0.05);
  const double width_m = pnh.param("width_m", 40.0), height_m = pnh.param("height_m", 40.0);
  if (!(g.resolution_m > 0.0) || !(width_m > 0.0) || !(height_m > 0.0))
    throw std::invalid_argument(who + ": resolution_m, width_m and height_m must be > 0");
  g.width = static_cast<int>(std::lround(width_m / g.resolution_m));
  g.height = static_cast<int>(std::lround(height_m / g.resolution_m));
  g.origin_x_m = pnh.param("origin_x_m", -0.5 * width_m);
  g.origin_y_m = pnh.param("origin_y_m", -0.5 * height_m);
  return g;
}

}  // namespace v2x_perception
