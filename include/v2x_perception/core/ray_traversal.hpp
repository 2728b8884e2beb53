#pragma once

// STL
#include <algorithm>
#include <cmath>
#include <limits>

// v2x_perception
#include "v2x_perception/core/grid_geometry.hpp"

namespace v2x_perception
{
/*!
 * Clips the segment p0 -> p1 (continuous grid coordinates, cells) to the grid rectangle
 * [0, width] x [0, height] (Liang-Barsky). Returns false if nothing of it lies inside.
 * t0/t1 are the kept parameter range of p0 + t (p1 - p0).
 */
inline bool clipSegmentToGrid(double x0, double y0, double x1, double y1, int width, int height, double& t0,
                              double& t1)
{
  t0 = 0.0;
  t1 = 1.0;
  const double dx = x1 - x0, dy = y1 - y0;
  const double p[4] = { -dx, dx, -dy, dy };
  const double q[4] = { x0, width - x0, y0, height - y0 };
  for (int i = 0; i < 4; ++i)
  {
    if (p[i] == 0.0)
    {
      if (q[i] < 0.0)
        return false;
      continue;
    }
    const double r = q[i] / p[i];
    if (p[i] < 0.0)
      t0 = std::max(t0, r);
    else
      t1 = std::min(t1, r);
    if (t0 > t1)
      return false;
  }
  return true;
}

/*!
 * Visits every grid cell that the segment from (x0, y0) to (x1, y1) passes through, in order,
 * from the cell of the start point to the cell of the end point (both given in continuous grid
 * coordinates, i.e. cells; use GridGeometry::toGridX/Y). Exact voxel traversal after Amanatides &
 * Woo (1987): no sampling, no skipped cells. Where the segment crosses a cell corner exactly, both
 * indices step at once (the side cells are only touched in a single point and are not visited).
 *
 * Parts of the segment outside the grid are clipped away. The visitor is called as
 * visit(int cx, int cy, bool is_last) and may return false to stop early.
 *
 * @return true if the end point's cell lies in the grid and was reached (so it is the last visited).
 */
template <typename Visitor>
bool traverseRay(double x0, double y0, double x1, double y1, int width, int height, Visitor&& visit)
{
  double t0, t1;
  if (!clipSegmentToGrid(x0, y0, x1, y1, width, height, t0, t1))
    return false;
  const double dx = x1 - x0, dy = y1 - y0;
  const bool end_inside = (t1 >= 1.0) && x1 >= 0.0 && y1 >= 0.0 && x1 < width && y1 < height;
  const double sx = x0 + t0 * dx, sy = y0 + t0 * dy;
  const double exf = x0 + t1 * dx, eyf = y0 + t1 * dy;
  int cx = std::min(std::max(static_cast<int>(std::floor(sx)), 0), width - 1);
  int cy = std::min(std::max(static_cast<int>(std::floor(sy)), 0), height - 1);
  const int step_x = dx > 0 ? 1 : (dx < 0 ? -1 : 0);
  const int step_y = dy > 0 ? 1 : (dy < 0 ? -1 : 0);
  // End cell: the cell of the end point, or where the ray leaves the grid. It can never lie
  // behind the start cell along an axis; rounding near borders could otherwise suggest that.
  auto endIndex = [](double v, int start, int step, int size) {
    int e = std::min(std::max(static_cast<int>(std::floor(v)), 0), size - 1);
    if (step > 0)
      e = std::max(e, start);
    else if (step < 0)
      e = std::min(e, start);
    else
      e = start;
    return e;
  };
  const int ex = endIndex(end_inside ? x1 : exf, cx, step_x, width);
  const int ey = endIndex(end_inside ? y1 : eyf, cy, step_y, height);

  constexpr double kInf = std::numeric_limits<double>::infinity();
  // Parameter t (over the whole original segment) at which the ray crosses the next x / y border.
  const double inv_dx = step_x != 0 ? 1.0 / dx : kInf;
  const double inv_dy = step_y != 0 ? 1.0 / dy : kInf;
  double t_max_x = step_x > 0 ? (cx + 1 - x0) * inv_dx : (step_x < 0 ? (cx - x0) * inv_dx : kInf);
  double t_max_y = step_y > 0 ? (cy + 1 - y0) * inv_dy : (step_y < 0 ? (cy - y0) * inv_dy : kInf);
  const double t_delta_x = step_x != 0 ? std::abs(inv_dx) : kInf;
  const double t_delta_y = step_y != 0 ? std::abs(inv_dy) : kInf;
  // Remaining steps per axis: the walk stays in the box spanned by the start and end cells, so
  // rounding can neither overshoot nor loop. Equal crossing times (an exact corner) step both.
  int nx = std::abs(ex - cx), ny = std::abs(ey - cy);
  while (true)
  {
    const bool last = (nx | ny) == 0;
    if (!visit(cx, cy, last && end_inside) || last)
      return last && end_inside;
    if (ny == 0 || (nx != 0 && t_max_x < t_max_y))
    {
      cx += step_x;
      t_max_x += t_delta_x;
      --nx;
    }
    else if (nx == 0 || t_max_y < t_max_x)
    {
      cy += step_y;
      t_max_y += t_delta_y;
      --ny;
    }
    else
    {
      cx += step_x;
      cy += step_y;
      t_max_x += t_delta_x;
      t_max_y += t_delta_y;
      --nx;
      --ny;
    }
  }
}

}  // namespace v2x_perception
