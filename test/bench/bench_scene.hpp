#pragma once
// The benchmark scene shared by bench_scan_integration and its numpy reference (--dump):
// a 16 m x 12 m room with two door gaps, five walking pedestrians, a moving SICK-like sensor.

#include <cmath>
#include <cstdint>
#include <fstream>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "v2x_perception/core/scan_integrator.hpp"

namespace bench
{
struct Scan
{
  v2x_perception::Pose2D pose;
  std::vector<float> ranges;
  double stamp_s;
};

struct Segment
{
  double x0, y0, x1, y1;
};

inline double raySegment(double ox, double oy, double dx, double dy, const Segment& s)
{
  const double ex = s.x1 - s.x0, ey = s.y1 - s.y0;
  const double den = dx * ey - dy * ex;
  if (std::abs(den) < 1e-12)
    return std::numeric_limits<double>::infinity();
  const double px = s.x0 - ox, py = s.y0 - oy;
  const double t = (px * ey - py * ex) / den;
  const double u = (px * dy - py * dx) / den;
  return (t > 0.0 && u >= 0.0 && u <= 1.0) ? t : std::numeric_limits<double>::infinity();
}

inline double rayCircle(double ox, double oy, double dx, double dy, double cx, double cy, double r)
{
  const double px = cx - ox, py = cy - oy;
  const double b = px * dx + py * dy;
  const double disc = b * b - (px * px + py * py - r * r);
  if (disc < 0.0)
    return std::numeric_limits<double>::infinity();
  const double t = b - std::sqrt(disc);
  return t > 0.0 ? t : std::numeric_limits<double>::infinity();
}

/*! n_scans scans of n_beams over 270 deg at 25 Hz; Gaussian noise (sigma 1 cm), seeded. */
inline std::vector<Scan> makeScans(int n_beams, int n_scans, double range_max = 20.0)
{
  // Room walls with door gaps in the left and right walls (beams through them: no echo).
  const std::vector<Segment> walls = { { -8, -6, 8, -6 }, { -8, 6, 8, 6 },  { -8, -6, -8, -1 }, { -8, 1, -8, 6 },
                                       { 8, -6, 8, 0 },   { 8, 2, 8, 6 },   { -2, -6, -2, -3 },  { 3, 3, 3, 6 } };
  std::mt19937 rng(42);
  std::normal_distribution<double> noise(0.0, 0.01);
  std::vector<Scan> scans;
  const double fov = 1.5 * M_PI, inc = fov / (n_beams - 1);
  for (int k = 0; k < n_scans; ++k)
  {
    const double t = k * 0.04;
    Scan s;
    s.stamp_s = 100.0 + t;
    s.pose = { -4.0 + 0.5 * t, -1.0 + 0.2 * std::sin(t), 0.1 * t };  // driving slowly, turning
    double ped[5][2];
    for (int p = 0; p < 5; ++p)
    {
      ped[p][0] = -5.0 + 2.5 * p;
      ped[p][1] = -4.5 + std::fmod(1.0 * t + 1.7 * p, 9.0);  // crossing the room at 1 m/s
    }
    s.ranges.resize(n_beams);
    for (int i = 0; i < n_beams; ++i)
    {
      const double a = s.pose.yaw - 0.75 * M_PI + i * inc;
      const double dx = std::cos(a), dy = std::sin(a);
      double r = std::numeric_limits<double>::infinity();
      for (const Segment& w : walls)
        r = std::min(r, raySegment(s.pose.x, s.pose.y, dx, dy, w));
      for (auto& p : ped)
        r = std::min(r, rayCircle(s.pose.x, s.pose.y, dx, dy, p[0], p[1], 0.25));
      s.ranges[i] = r < range_max ? static_cast<float>(r + noise(rng)) : std::numeric_limits<float>::infinity();
    }
    scans.push_back(std::move(s));
  }
  return scans;
}

inline v2x_perception::LaserScanView view(const Scan& s, int n_beams, double range_max = 20.0)
{
  v2x_perception::LaserScanView v;
  v.angle_min = -0.75 * M_PI;
  v.angle_increment = 1.5 * M_PI / (n_beams - 1);
  v.angle_max = 0.75 * M_PI;
  v.range_min = 0.05;
  v.range_max = range_max;
  v.ranges = s.ranges.data();
  v.count = s.ranges.size();
  v.stamp_s = s.stamp_s;
  return v;
}

inline v2x_perception::GridGeometry benchGeometry()
{
  v2x_perception::GridGeometry g;
  g.resolution_m = 0.05;
  g.width = g.height = 800;
  g.origin_x_m = g.origin_y_m = -20.0;
  return g;
}

/*! Raw dump for the numpy reference: int32 n_scans, int32 n_beams, then per scan
 *  float64 x, y, yaw, stamp and float32 ranges[n_beams]. */
inline void dump(const std::string& path, const std::vector<Scan>& scans)
{
  std::ofstream out(path, std::ios::binary);
  const int32_t n = static_cast<int32_t>(scans.size()), b = static_cast<int32_t>(scans.front().ranges.size());
  out.write(reinterpret_cast<const char*>(&n), 4);
  out.write(reinterpret_cast<const char*>(&b), 4);
  for (const Scan& s : scans)
  {
    const double h[4] = { s.pose.x, s.pose.y, s.pose.yaw, s.stamp_s };
    out.write(reinterpret_cast<const char*>(h), sizeof(h));
    out.write(reinterpret_cast<const char*>(s.ranges.data()), 4 * s.ranges.size());
  }
}

}  // namespace bench
