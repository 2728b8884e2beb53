#include "v2x_perception/core/grid_resampling.hpp"

// STL
#include <cmath>
#include <limits>
#include <stdexcept>

namespace v2x_perception
{
void resampleNearest(const GridGeometry& src, const std::vector<float>& src_values, const GridGeometry& dst,
                     const Eigen::Isometry2d& src_from_dst, std::vector<float>& dst_values)
{
  if (src_values.size() != src.size())
    throw std::invalid_argument("resampleNearest: src_values does not match the source geometry");
  dst_values.assign(dst.size(), std::numeric_limits<float>::quiet_NaN());
  const Eigen::Matrix2d R = src_from_dst.linear();
  const Eigen::Vector2d step_x = R.col(0) * (dst.resolution_m / src.resolution_m);
  for (int y = 0; y < dst.height; ++y)
  {
    // Continuous source cell coordinates of the row's first centre; then one step per cell.
    const Eigen::Vector2d p0 = src_from_dst * Eigen::Vector2d(dst.centreX(0), dst.centreY(y));
    Eigen::Vector2d q(src.toGridX(p0.x()), src.toGridY(p0.y()));
    float* row = dst_values.data() + static_cast<size_t>(y) * dst.width;
    for (int x = 0; x < dst.width; ++x, q += step_x)
    {
      const double fx = std::floor(q.x()), fy = std::floor(q.y());
      if (fx >= 0.0 && fy >= 0.0 && fx < src.width && fy < src.height)
        row[x] = src_values[src.linear(static_cast<int>(fx), static_cast<int>(fy))];
    }
  }
}

}  // namespace v2x_perception
