#pragma once

// STL
#include <vector>

// Eigen
#include <Eigen/Geometry>

// v2x_perception
#include "v2x_perception/core/grid_geometry.hpp"

namespace v2x_perception
{
/*!
 * A grid's values on another grid: each destination cell takes the value of the source cell
 * under its centre (nearest neighbour), NaN where the centre falls outside the source. This is
 * how a map of another size, resolution or frame (Gmapping's, 2D-converted) becomes the static
 * layer of the dynamic grid.
 * @param src_from_dst pose of the destination frame in the source frame (x_src = T x_dst).
 * @param[out] dst_values size dst.size(), row-major.
 */
void resampleNearest(const GridGeometry& src, const std::vector<float>& src_values, const GridGeometry& dst,
                     const Eigen::Isometry2d& src_from_dst, std::vector<float>& dst_values);

}  // namespace v2x_perception
