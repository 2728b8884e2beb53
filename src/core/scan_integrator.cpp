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
//! Segmentation: the shallowest incidence at which a surface's consecutive echoes still belong
//! together [rad], and the range noise margin (3 sigma of a SICK LMS1xx) [m].
const double kSegmentIncidenceRad = 10.0 * M_PI / 180.0;
constexpr double kSegmentNoiseM = 0.03;
//! Collinear echoes farther apart than this are not taken for one surface [m].
constexpr double kSegmentMaxGapM = 1.5;
//! Shorter segments are judged echo by echo: a pedestrian (who may have stood in the static
//! layer and is walking out of it) is never outvoted by its own old cells [m].
constexpr double kStructureMinLengthM = 1.0;
}  // namespace

bool ScanIntegrator::collinear(const Hit& a, const Hit& b, double px, double py, double inv_res)
{
  // b lies between a and p, within the noise margin of the line through them (grid cells), and
  // the two steps differ by at most 2x (a straight surface; not an object's outline in front of
  // a far wall, which lies on a line nearly along the beams).
  const double ux = px - a.x, uy = py - a.y, vx = b.x - a.x, vy = b.y - a.y;
  const double wx = px - b.x, wy = py - b.y;
  const double length2 = ux * ux + uy * uy, along = ux * vx + uy * vy;
  const double step1 = vx * vx + vy * vy, step2 = wx * wx + wy * wy;
  const double gap = kSegmentMaxGapM * inv_res, noise = kSegmentNoiseM * inv_res;
  if (!(along > 0.0 && along < length2) || length2 > 4.0 * gap * gap || step2 > 4.0 * step1 || step1 > 4.0 * step2)
    return false;
  const double cross = ux * vy - uy * vx;
  return cross * cross <= noise * noise * length2;
}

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
  hits_.clear();
  if (!(std::abs(sx) < kMaxCellCoordinate && std::abs(sy) < kMaxCellCoordinate))
  {
    stats.ignored = scan.count;  // a sensor this far from the grid: nothing to integrate
    return stats;
  }
  beams_.reserve(scan.count);
  reach_.assign(scan.count, 0.0f);
  // Beam directions by incremental rotation: one sin/cos per scan instead of per beam.
  const double a0 = pose.yaw + scan.angle_min;
  double c = std::cos(a0), s = std::sin(a0);
  const double dc = std::cos(scan.angle_increment), ds = std::sin(scan.angle_increment);
  // Breakpoint distance per metre of range (Borges and Aldon 2004).
  const double dtheta = std::abs(scan.angle_increment);
  const double break_per_m = std::sin(dtheta) / std::sin(std::max(kSegmentIncidenceRad - dtheta, 1e-3));
  double previous_range = 0.0;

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
      const bool inside = g.contains({ cx, cy });
      if (!inside)
        ++stats.hits_outside_grid;
      const size_t n = hits_.size();
      bool continues = false, close = false;
      if (n >= 1 && hits_[n - 1].beam + 1 == i)
      {
        continues = close = std::abs(r - previous_range) <= previous_range * break_per_m + kSegmentNoiseM;
        if (!continues && n >= 2 && hits_[n - 2].beam + 2 == i && collinear(hits_[n - 2], hits_[n - 1], ex, ey, inv_res))
        {
          // A surface at grazing incidence: its echoes lie farther apart than the breakpoint
          // distance, but on a line. The middle echo, alone so far, joins the first one's segment.
          if (hits_[n - 1].segment == n - 1)
            hits_[n - 1].segment = hits_[n - 2].segment;
          continues = true;
        }
      }
      const uint32_t segment = continues ? hits_.back().segment : static_cast<uint32_t>(n);
      if (close)
        hits_[segment].close_join = true;
      hits_.push_back({ inside ? g.linear(cx, cy) : kOutside, segment, static_cast<uint32_t>(i),
                        static_cast<float>(ex), static_cast<float>(ey), false });
      previous_range = r;
      reach_[i] = static_cast<float>(r * inv_res);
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
  min_length2_cells_ = kStructureMinLengthM * kStructureMinLengthM * inv_res * inv_res;
  applyHits(grid);
  // Pass 2: free space along every beam (the hit cells are already taken for this update).
  for (const Beam& b : beams_)
    grid.observeFreeAlongRay(sx, sy, b.end_x, b.end_y, b.no_return);
  if (params_.clear_between_beams)
    clearBetweenBeams(scan, sx, sy, pose.yaw, grid);
  grid.endUpdate();
  return stats;
}

void ScanIntegrator::clearBetweenBeams(const LaserScanView& scan, double sx, double sy, double yaw,
                                       DynamicOccupancyGrid& grid)
{
  const int w = grid.geometry().width;
  const double a0 = yaw + scan.angle_min;
  // (Copied: observeFree() may drop cells from the active list.)
  between_.clear();
  for (const uint32_t cell : grid.activeCells())
  {
    if (grid.observedInThisUpdate(cell))
      continue;
    const double dx = (cell % w) + 0.5 - sx, dy = (cell / w) + 0.5 - sy;
    const double d = std::hypot(dx, dy);
    double f = (std::atan2(dy, dx) - a0) / scan.angle_increment;
    const double turn = 2.0 * M_PI / std::abs(scan.angle_increment);
    f = std::fmod(f, turn);
    if (f < 0.0)
      f += turn;
    const size_t i = static_cast<size_t>(f);
    // Both beams on either side end at least a cell beyond it (echoes only: a no-return beam may
    // have stopped at structure before it).
    if (i + 1 < scan.count && reach_[i] > d + 1.0 && reach_[i + 1] > d + 1.0)
      between_.push_back(cell);
  }
  for (const uint32_t cell : between_)
    grid.observeFree(cell);
}

bool ScanIntegrator::isolated(size_t first, size_t end) const
{
  // A line of echoes each farther from the next than an object's outline allows: a surface at
  // grazing incidence.
  if (end - first >= 3)
    return !hits_[first].close_join;
  if (end - first != 1)
    return false;
  // Alone, unless a neighbouring beam's echo lies in front of it on an object (a segment with
  // close echoes): then it may be the visible sliver of something that object hides.
  const Hit& h = hits_[first];
  auto hides = [&](size_t k) {
    const Hit& o = hits_[k];
    return (o.beam + 1 == h.beam || h.beam + 1 == o.beam) && reach_[o.beam] < reach_[h.beam] &&
           hits_[o.segment].close_join;
  };
  return !(first > 0 && hides(first - 1)) && !(first + 1 < hits_.size() && hides(first + 1));
}

void ScanIntegrator::applyHits(DynamicOccupancyGrid& grid)
{
  const size_t n = hits_.size();
  for (size_t first = 0; first < n;)
  {
    size_t end = first + 1;
    while (end < n && hits_[end].segment == first)
      ++end;
    // Judged on the grid as it was before this scan's hits.
    using Context = DynamicOccupancyGrid::EchoContext;
    Context context = Context::kCellOnly;
    if (params_.isolated_echoes_static && isolated(first, end))
      context = Context::kLone;
    else if (params_.structure_by_segment && end - first >= 3)
    {
      size_t inside = 0, motion = 0;
      for (size_t k = first; k < end; ++k)
        if (hits_[k].cell != kOutside)
        {
          ++inside;
          motion += grid.hitIsMotion(hits_[k].cell) ? 1 : 0;
        }
      const double dx = hits_[end - 1].x - hits_[first].x, dy = hits_[end - 1].y - hits_[first].y;
      if (dx * dx + dy * dy >= min_length2_cells_)
        context = 2 * motion < inside ? Context::kOnStructure : Context::kCellOnly;
      else if (motion >= 2 && 2 * motion >= inside)
        context = Context::kOnMover;  // an object that moves: all of it (also where it stood)
    }
    for (size_t k = first; k < end; ++k)
      if (hits_[k].cell != kOutside)
        grid.observeHit(hits_[k].cell, context);
    first = end;
  }
}

}  // namespace v2x_perception
