#pragma once

// STL
#include <cmath>
#include <stdexcept>
#include <vector>

// Eigen
#include <Eigen/Geometry>

// v2x_perception
#include "v2x_perception/core/grid_geometry.hpp"

namespace v2x_perception
{
/*!
 * A grid's values on another grid: each destination cell takes the value of the source cell
 * under its centre (nearest neighbour), `outside` where the centre falls outside the source. This
 * is how a map of another size, resolution or frame (Gmapping's, 2D-converted) becomes the static
 * layer of the dynamic grid; on Table 1 bands (int8) it copies bytes, so a 4000 x 4000 map is
 * never converted as a whole.
 * @param src_from_dst pose of the destination frame in the source frame (x_src = T x_dst).
 * @param[out] dst_values size dst.size(), row-major.
 * @throw std::invalid_argument if src_values does not match src.
 */
template <class Value>
void resampleNearest(const GridGeometry& src, const std::vector<Value>& src_values, const GridGeometry& dst,
                     const Eigen::Isometry2d& src_from_dst, Value outside, std::vector<Value>& dst_values)
{
  if (src_values.size() != src.size())
    throw std::invalid_argument("resampleNearest: src_values does not match the source geometry");
  dst_values.assign(dst.size(), outside);
  const Eigen::Vector2d step_x = src_from_dst.linear().col(0) * (dst.resolution_m / src.resolution_m);
  for (int y = 0; y < dst.height; ++y)
  {
    // Continuous source cell coordinates of the row's first centre; then one step per cell.
    const Eigen::Vector2d p0 = src_from_dst * Eigen::Vector2d(dst.centreX(0), dst.centreY(y));
    Eigen::Vector2d q(src.toGridX(p0.x()), src.toGridY(p0.y()));
    Value* row = dst_values.data() + static_cast<size_t>(y) * dst.width;
    for (int x = 0; x < dst.width; ++x, q += step_x)
    {
      const double fx = std::floor(q.x()), fy = std::floor(q.y());
      if (fx >= 0.0 && fy >= 0.0 && fx < src.width && fy < src.height)
        row[x] = src_values[src.linear(static_cast<int>(fx), static_cast<int>(fy))];
    }
  }
}

}  // namespace v2x_perception
