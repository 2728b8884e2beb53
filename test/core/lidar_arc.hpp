#pragma once
// Test and benchmark helper: what a 2D lidar sees of a round object (no ROS, no simulator).

#include <cmath>
#include <vector>

#include <Eigen/Core>

#include "v2x_perception/core/grid_geometry.hpp"

namespace v2x_perception
{
namespace testing
{
/*!
 * Marks in `p` (probability per cell of `g`) what a 2D lidar at `sensor` sees of a disc (centre,
 * radius): the cell of each beam's first hit at 0.875 (band 100), beams every `step_deg`; beams
 * `gap_from`..`gap_to` (counted from the first beam on the disc) left out, as an occlusion would.
 */
inline void addLidarArc(const GridGeometry& g, const Eigen::Vector2d& sensor, const Eigen::Vector2d& centre,
                        double radius, std::vector<float>& p, double step_deg = 0.5, int gap_from = -1,
                        int gap_to = -1)
{
  const Eigen::Vector2d to = centre - sensor;
  const double dist = to.norm(), bearing = std::atan2(to.y(), to.x());
  const double half = std::asin(radius / dist);
  int beam = 0;
  for (double a = bearing - half; a <= bearing + half; a += step_deg * M_PI / 180.0, ++beam)
  {
    if (beam >= gap_from && beam <= gap_to)
      continue;
    const Eigen::Vector2d u(std::cos(a), std::sin(a));
    const double b = u.dot(to), disc = b * b - (dist * dist - radius * radius);
    if (disc < 0.0)
      continue;
    const Eigen::Vector2d hit = sensor + (b - std::sqrt(disc)) * u;
    const CellIndex c = g.cellOf(hit.x(), hit.y());
    if (g.contains(c))
      p[g.linear(c)] = 0.875f;
  }
}

/*! addLidarArc() on an empty grid. */
inline std::vector<float> lidarArc(const GridGeometry& g, const Eigen::Vector2d& sensor, const Eigen::Vector2d& centre,
                                   double radius, double step_deg = 0.5, int gap_from = -1, int gap_to = -1)
{
  std::vector<float> p(g.size(), 0.0f);
  addLidarArc(g, sensor, centre, radius, p, step_deg, gap_from, gap_to);
  return p;
}
}  // namespace testing
}  // namespace v2x_perception
