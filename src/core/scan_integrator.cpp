#include "v2x_perception/core/scan_integrator.hpp"

// STL
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

// v2x_perception

namespace v2x_perception
{
namespace
{
//! Cell coordinates beyond this magnitude are no cell of any grid (and would overflow an int).
constexpr double kMaxCellCoordinate = 1e9;
}  // namespace

std::string ScanIntegratorParams::validate() const
{
  if (!(no_return_clear_range_m >= 0.0) || !std::isfinite(no_return_clear_range_m))
    return "no_return_clear_range_m must be >= 0";
  if (!(max_hit_range_m >= 0.0) || !std::isfinite(max_hit_range_m))
    return "max_hit_range_m must be >= 0";
  return "";
}

ScanIntegrator::ScanIntegrator(const ScanIntegratorParams& params) : params_(params)
{
  const std::string err = params_.validate();
  if (!err.empty())
    throw std::invalid_argument("ScanIntegrator: " + err);
}

std::string ScanIntegrator::validate(const LaserScanView& scan)
{
  std::ostringstream err;
  if (!std::isfinite(scan.angle_min) || !std::isfinite(scan.angle_max) || !std::isfinite(scan.angle_increment))
    err << "non-finite angles";
  else if (scan.angle_increment == 0.0)
    err << "angle_increment is 0";
  else if (!(scan.range_max > scan.range_min) || !std::isfinite(scan.range_max) || !(scan.range_min >= 0.0))
    err << "range_min " << scan.range_min << " / range_max " << scan.range_max << " are not a valid range";
  else if (scan.count == 0 || scan.ranges == nullptr)
    err << "no ranges";
  else
  {
    const double beams = (scan.angle_max - scan.angle_min) / scan.angle_increment + 1.0;
    if (!(beams > 0.0) || std::abs(beams - static_cast<double>(scan.count)) > 1.0 + 1e-6)
      err << scan.count << " ranges do not match the angles (angle_min " << scan.angle_min << ", angle_max "
          << scan.angle_max << ", angle_increment " << scan.angle_increment << " give " << beams << " beams)";
  }
  return err.str();
}

ScanStats ScanIntegrator::integrate(const LaserScanView& scan, const Pose2D& pose, DynamicOccupancyGrid& grid)
{
  ScanStats stats;
  const GridGeometry& g = grid.geometry();
  const double inv_res = 1.0 / g.resolution_m;
  const double sx = g.toGridX(pose.x), sy = g.toGridY(pose.y);
  const double hit_limit =
      params_.max_hit_range_m > 0.0 ? std::min(params_.max_hit_range_m, scan.range_max) : scan.range_max;
  const double clear_range = std::min(params_.no_return_clear_range_m, scan.range_max);

  grid.beginUpdate(scan.stamp_s);
  beams_.clear();
  if (!(std::abs(sx) < kMaxCellCoordinate && std::abs(sy) < kMaxCellCoordinate))
  {
    stats.ignored = scan.count;  // a sensor this far from the grid: nothing to integrate
    return stats;
  }
  beams_.reserve(scan.count);
  // Beam directions by incremental rotation: one sin/cos per scan instead of per beam.
  const double a0 = pose.yaw + scan.angle_min;
  double c = std::cos(a0), s = std::sin(a0);
  const double dc = std::cos(scan.angle_increment), ds = std::sin(scan.angle_increment);

  // Pass 1: hits, so that no beam of this scan clears a cell holding an echo.
  for (size_t i = 0; i < scan.count; ++i)
  {
    const double r = scan.ranges[i];
    if (i > 0)
    {
      const double c2 = c * dc - s * ds;
      s = s * dc + c * ds;
      c = c2;
    }
    if (r == -std::numeric_limits<double>::infinity())
    {
      // REP 117: something within range_min. Its distance is unknown, so no cell is marked, and
      // the beam saw no free space.
      ++stats.too_close;
      continue;
    }
    const bool zero_no_return = r == 0.0 && params_.zero_range_is_no_return;
    if (!zero_no_return && (std::isnan(r) || r < scan.range_min))
    {
      ++stats.ignored;
      continue;
    }
    if (r < hit_limit && !zero_no_return)
    {
      const double ex = sx + r * c * inv_res, ey = sy + r * s * inv_res;
      // An end point this far (a bogus range_max) is no cell of any grid, and its cast to int
      // would be undefined.
      if (!(std::abs(ex) < kMaxCellCoordinate && std::abs(ey) < kMaxCellCoordinate))
      {
        ++stats.ignored;
        continue;
      }
      const int cx = static_cast<int>(std::floor(ex)), cy = static_cast<int>(std::floor(ey));
      if (g.contains({ cx, cy }))
        grid.observeHit(g.linear(cx, cy));
      else
        ++stats.hits_outside_grid;
      ++stats.hits;
      beams_.push_back({ ex, ey, false });
    }
    else
    {
      ++stats.no_return;
      if (clear_range > 0.0)
        beams_.push_back({ sx + clear_range * c * inv_res, sy + clear_range * s * inv_res, true });
    }
  }
  // Pass 2: free space along every beam (the hit cells are already taken for this update).
  for (const Beam& b : beams_)
    grid.observeFreeAlongRay(sx, sy, b.end_x, b.end_y, b.no_return);
  grid.endUpdate();
  return stats;
}

}  // namespace v2x_perception
