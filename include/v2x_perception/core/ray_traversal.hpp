#pragma once

// STL
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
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
    // The division is skipped where its result cannot move t0 / t1 (q / p <= 0 for an entering
    // side, q / p >= 1 for a leaving one): the common case of a segment inside the grid.
    if (p[i] < 0.0)
    {
      if (!(q[i] >= 0.0))
        t0 = std::max(t0, q[i] / p[i]);
    }
    else if (!(q[i] >= p[i]))
    {
      t1 = std::min(t1, q[i] / p[i]);
    }
    if (t0 > t1)
      return false;
  }
  return true;
}

namespace detail
{
/*! Number of bits of v (0 for 0): v < 2^bitWidth(v). */
inline int bitWidth(uint64_t v)
{
  int bits = 0;
  for (int shift = 32; shift > 0; shift /= 2)
    if (v >> shift)
    {
      v >>= shift;
      bits += shift;
    }
  return bits + static_cast<int>(v);
}

/*! Start and end cells of a clipped segment: what both traversals below walk between. */
struct RayCells
{
  double dx, dy;         //!< p1 - p0
  int cx, cy;            //!< start cell
  int step_x, step_y;    //!< -1, 0, 1
  int nx, ny;            //!< steps to the end cell along x / y
  bool end_inside;       //!< the end point's cell lies in the grid
};

/*! Clips the segment and finds its start and end cells; false if it misses the grid. */
inline bool rayCells(double x0, double y0, double x1, double y1, int width, int height, RayCells& r)
{
  double t0, t1;
  if (!clipSegmentToGrid(x0, y0, x1, y1, width, height, t0, t1))
    return false;
  const double dx = x1 - x0, dy = y1 - y0;
  r.dx = dx;
  r.dy = dy;
  r.end_inside = (t1 >= 1.0) && x1 >= 0.0 && y1 >= 0.0 && x1 < width && y1 < height;
  const double sx = x0 + t0 * dx, sy = y0 + t0 * dy;
  const double exf = x0 + t1 * dx, eyf = y0 + t1 * dy;
  r.cx = std::min(std::max(static_cast<int>(std::floor(sx)), 0), width - 1);
  r.cy = std::min(std::max(static_cast<int>(std::floor(sy)), 0), height - 1);
  r.step_x = dx > 0 ? 1 : (dx < 0 ? -1 : 0);
  r.step_y = dy > 0 ? 1 : (dy < 0 ? -1 : 0);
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
  const int ex = endIndex(r.end_inside ? x1 : exf, r.cx, r.step_x, width);
  const int ey = endIndex(r.end_inside ? y1 : eyf, r.cy, r.step_y, height);
  r.nx = std::abs(ex - r.cx);
  r.ny = std::abs(ey - r.cy);
  return true;
}

/*!
 * Crossing times of traverseRay() along one axis: the parameter t (over the whole segment) of
 * the next border, advanced by one cell per step exactly as traverseRay() does (the same
 * floating-point operations in the same order, so the same values).
 */
struct AxisCrossings
{
  double t_max, t_delta;
  AxisCrossings(int c, int step, double p0, double d)
  {
    constexpr double kInf = std::numeric_limits<double>::infinity();
    const double inv = step != 0 ? 1.0 / d : kInf;
    t_max = step > 0 ? (c + 1 - p0) * inv : (step < 0 ? (c - p0) * inv : kInf);
    t_delta = step != 0 ? std::abs(inv) : kInf;
  }
};
}  // namespace detail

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
 * This is the reference implementation; traverseRayLinear() visits the same cells faster.
 *
 * @return true if the end point's cell lies in the grid and was reached (so it is the last visited).
 */
template <typename Visitor>
bool traverseRay(double x0, double y0, double x1, double y1, int width, int height, Visitor&& visit)
{
  detail::RayCells r;
  if (!detail::rayCells(x0, y0, x1, y1, width, height, r))
    return false;
  int cx = r.cx, cy = r.cy;
  const int step_x = r.step_x, step_y = r.step_y;
  const bool end_inside = r.end_inside;
  // Parameter t (over the whole original segment) at which the ray crosses the next x / y border.
  const detail::AxisCrossings ax(cx, step_x, x0, r.dx), ay(cy, step_y, y0, r.dy);
  double t_max_x = ax.t_max, t_max_y = ay.t_max;
  const double t_delta_x = ax.t_delta, t_delta_y = ay.t_delta;
  // Remaining steps per axis: the walk stays in the box spanned by the start and end cells, so
  // rounding can neither overshoot nor loop. Equal crossing times (an exact corner) step both.
  int nx = r.nx, ny = r.ny;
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

/*!
 * The same traversal as traverseRay() (the same cells in the same order, the same return value),
 * for inner loops: the visitor gets the row-major cell index, visit(size_t cell), and may return
 * false to stop early.
 *
 * Faster because the choice between an x and a y step, which depends on the data and so defeats
 * branch prediction, is taken without a branch from an integer: e = (distance to the next x
 * border) * |dy| - (distance to the next y border) * |dx|, in fixed point (2^-16 to 2^-32
 * cell^2), whose sign is that of t_max_x - t_max_y and which changes by a constant per step. Where
 * it fits beside the cell index in one 64-bit integer (as for an 800 x 800 grid), one addition
 * per step moves both. Its rounding is bounded, and so is that of traverseRay()'s crossing times;
 * where |e| lies within the sum of both bounds (an exact or almost exact corner; once in some
 * 60,000 steps of the benchmark's scans), the step is decided from traverseRay()'s own crossing
 * times, recomputed with the same floating-point operations. Rays this cannot bound (non-finite,
 * far outside, or with a tiny non-zero slope) are walked by traverseRay() itself.
 */
template <typename Visitor>
bool traverseRayLinear(double x0, double y0, double x1, double y1, int width, int height, Visitor&& visit)
{
  detail::RayCells r;
  if (!detail::rayCells(x0, y0, x1, y1, width, height, r))
    return false;
  const size_t w = static_cast<size_t>(width);
  size_t cell = static_cast<size_t>(r.cy) * w + static_cast<size_t>(r.cx);
  const size_t inc_x = static_cast<size_t>(static_cast<ptrdiff_t>(r.step_x));
  const size_t inc_y = static_cast<size_t>(static_cast<ptrdiff_t>(r.step_y) * static_cast<ptrdiff_t>(w));
  int nx = r.nx, ny = r.ny;
  if (nx != 0 && ny != 0)
  {
    const double adx = std::abs(r.dx), ady = std::abs(r.dy);
    const double dist_x = r.step_x > 0 ? (r.cx + 1 - x0) : (x0 - r.cx);
    const double dist_y = r.step_y > 0 ? (r.cy + 1 - y0) : (y0 - r.cy);
    // Bound of |e| over the walk (cell^2); also catches NaN and infinities.
    const double mag = (std::abs(dist_x) + nx + 1) * ady + (std::abs(dist_y) + ny + 1) * adx;
    if (!(mag < 0x1p29) || !(adx >= 0x1p-20) || !(ady >= 0x1p-20))
      return traverseRay(x0, y0, x1, y1, width, height,
                         [&visit, w](int cx, int cy, bool) { return visit(static_cast<size_t>(cy) * w + cx); });
    // Fixed point of 2^-scale_bits cell^2. Where e fits beside the cell index in one integer
    // (v = e 2^cell_bits + cell, at least 2^-16 cell^2), the common loop below updates both at once.
    const int cell_bits = std::max(detail::bitWidth(w * static_cast<size_t>(height) - 1), 1);
    const int mag_bits = detail::bitWidth(static_cast<uint64_t>(mag));  // mag < 2^mag_bits
    const int packed_bits = 60 - cell_bits - mag_bits;
    const bool packed = packed_bits >= 16;
    const int scale_bits = packed ? std::min(packed_bits, 32) : 32;
    const double scale = static_cast<double>(int64_t{ 1 } << scale_bits);
    int64_t e = static_cast<int64_t>((dist_x * ady - dist_y * adx) * scale);
    const int64_t de_x = static_cast<int64_t>(ady * scale);  // added by an x step
    const int64_t de_y = static_cast<int64_t>(adx * scale);  // subtracted by a y step
    // Below this |e| its sign may disagree with traverseRay()'s t_max_x - t_max_y. Those crossing
    // times are off by at most (2 steps + 4) roundings of 2^-53 of their size, (2 n + 4) mag 2^-53
    // in e; e is off by 3 mag 2^-53 from its start value, plus under one unit from its start and
    // per step. Four times that plus 1024 units: a wide margin, and a tie in 10^4 - 10^8 steps.
    const double n = static_cast<double>(nx + ny);
    const int64_t tie_e =
        static_cast<int64_t>(4.0 * (2.0 + n + (n + 4.0) * mag * (scale * 0x1p-53))) + 1024;
    const size_t diff_inc = inc_x - inc_y;
    const int64_t diff_de = de_x + de_y;
    // traverseRay()'s own choice at a (near) tie after i x and j y steps, from its crossing times
    // (computed at the first tie only): x first, then y, else both (diagonal).
    bool exact_ready = false;
    double tx = 0.0, ty = 0.0, tdx = 0.0, tdy = 0.0;
    int ix = 0, iy = 0;
    auto exactStep = [&](int i, int j, bool& step_x, bool& step_y) {
      if (!exact_ready)
      {
        const detail::AxisCrossings ax(r.cx, r.step_x, x0, r.dx), ay(r.cy, r.step_y, y0, r.dy);
        tx = ax.t_max;
        tdx = ax.t_delta;
        ty = ay.t_max;
        tdy = ay.t_delta;
        exact_ready = true;
      }
      for (; ix < i; ++ix)
        tx += tdx;
      for (; iy < j; ++iy)
        ty += tdy;
      step_x = !(ty < tx);
      step_y = !(tx < ty);
      cell += (step_x ? inc_x : 0) + (step_y ? inc_y : 0);
      e += (step_x ? de_x : 0) - (step_y ? de_y : 0);
    };
    // The common case: the nx-th x border comes before the (ny + 1)-th y border, and the ny-th y
    // border before the (nx + 1)-th x border (both clear of a tie). Then the nx + ny steps are the
    // nx + ny earliest crossings, no axis runs out before the end, and the walk needs no counters.
    const int64_t tie_e_y = tie_e + de_y;  // |e| <= tie_e  <=>  |e_y + de_y| <= tie_e
    const int64_t e_end_x = e + (nx - 1) * de_x - ny * de_y;
    const int64_t e_end_y = e + nx * de_x - (ny - 1) * de_y;
    if (e_end_x < -tie_e && e_end_y > tie_e && packed)
    {
      const int64_t one = int64_t{ 1 } << cell_bits;
      const size_t cell_mask = static_cast<size_t>(one - 1);
      int64_t v = e * one + static_cast<int64_t>(cell);
      const int64_t dv_x = de_x * one + r.step_x;  // an x step changes e and the cell
      const int64_t dv_y = -de_y * one + static_cast<int64_t>(r.step_y) * width;
      const int64_t dv_diff = dv_x - dv_y;
      const int64_t tie_v = tie_e * one;                                     // |e| <= tie_e  <=>
      const uint64_t tie_width = static_cast<uint64_t>(2 * tie_e + 1) * one;  // v + tie_v < tie_width
      for (int left = nx + ny; left > 0;)
      {
        if (!visit(static_cast<size_t>(v) & cell_mask))
          return false;
        if (static_cast<uint64_t>(v + tie_v) >= tie_width)
        {
          const int64_t x_step = v >> 63;  // all ones for an x step (e < 0), else 0
          v = (v + dv_y) + (dv_diff & x_step);
          --left;
          continue;
        }
        e = v >> cell_bits;
        cell = static_cast<size_t>(v) & cell_mask;
        bool sx, sy;
        exactStep(std::abs(static_cast<int>(cell % w) - r.cx), std::abs(static_cast<int>(cell / w) - r.cy), sx, sy);
        v = e * one + static_cast<int64_t>(cell);
        left -= static_cast<int>(sx) + static_cast<int>(sy);
      }
      visit(static_cast<size_t>(v) & cell_mask);
      return r.end_inside;
    }
    if (e_end_x < -tie_e && e_end_y > tie_e)
    {
      for (int left = nx + ny; left > 0;)
      {
        if (!visit(cell))
          return false;
        // Masks rather than conditionals (compilers turn those into the very branch avoided
        // here); e_y and cell_y (the y step) are computed off the dependency chain.
        const int64_t e_y = e - de_y;
        if (static_cast<uint64_t>(e_y + tie_e_y) > static_cast<uint64_t>(2 * tie_e))
        {
          const int64_t x_step = e >> 63;  // all ones for an x step (e < 0), else 0
          cell = (cell + inc_y) + (diff_inc & static_cast<size_t>(x_step));
          e = e_y + (diff_de & x_step);
          --left;
          continue;
        }
        // Both axes have steps left here (e is clear of a tie where one has not).
        bool sx, sy;
        exactStep(std::abs(static_cast<int>(cell % w) - r.cx), std::abs(static_cast<int>(cell / w) - r.cy), sx, sy);
        left -= static_cast<int>(sx) + static_cast<int>(sy);
      }
      visit(cell);
      return r.end_inside;
    }
    // Otherwise with per-axis counters, as traverseRay().
    const int nx0 = nx, ny0 = ny;
    do
    {
      if (!visit(cell))
        return false;
      if (static_cast<uint64_t>(e + tie_e) > static_cast<uint64_t>(2 * tie_e))
      {
        const int64_t x_step = e >> 63;
        cell += inc_y + (diff_inc & static_cast<size_t>(x_step));
        e += (diff_de & x_step) - de_y;
        nx += static_cast<int>(x_step);
        ny -= 1 + static_cast<int>(x_step);
        continue;
      }
      bool sx, sy;
      exactStep(nx0 - nx, ny0 - ny, sx, sy);
      nx -= sx;
      ny -= sy;
    } while (nx != 0 && ny != 0);
  }
  for (; nx != 0; --nx, cell += inc_x)
    if (!visit(cell))
      return false;
  for (; ny != 0; --ny, cell += inc_y)
    if (!visit(cell))
      return false;
  visit(cell);
  return r.end_inside;
}

}  // namespace v2x_perception
