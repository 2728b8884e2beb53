#pragma once
// Generated 3D sensor data with ground truth, shared by the point cloud / static mapping gtests
// and benchmarks: an analytic ray caster against a ground plane, axis-aligned boxes (kerbs,
// walls, tables) and vertical cylinders (pedestrians), plus a 64-beam lidar and a depth camera.

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

namespace synthetic
{
constexpr double kNoHit = std::numeric_limits<double>::infinity();

struct Box
{
  double min_x, min_y, min_z, max_x, max_y, max_z;
};

struct Cylinder  // vertical, standing on z = base_z
{
  double x, y, radius, height, base_z = 0.0;
};

struct Scene
{
  bool ground = true;  //!< plane z = 0
  std::vector<Box> boxes;
  std::vector<Cylinder> cylinders;
};

/*! What a ray hit: the distance along the unit direction, and whether it was an obstacle. */
struct Hit
{
  double t = kNoHit;
  enum Kind { kNone, kGround, kBox, kCylinder } kind = kNone;
  int index = -1;
};

inline double rayBox(const double o[3], const double d[3], const Box& b)
{
  const double lo[3] = { b.min_x, b.min_y, b.min_z }, hi[3] = { b.max_x, b.max_y, b.max_z };
  double t0 = 0.0, t1 = kNoHit;
  for (int a = 0; a < 3; ++a)
  {
    if (std::abs(d[a]) < 1e-12)
    {
      if (o[a] < lo[a] || o[a] > hi[a])
        return kNoHit;
      continue;
    }
    double ta = (lo[a] - o[a]) / d[a], tb = (hi[a] - o[a]) / d[a];
    if (ta > tb)
      std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
    if (t0 > t1)
      return kNoHit;
  }
  return t0 > 1e-9 ? t0 : kNoHit;
}

inline double rayCylinder(const double o[3], const double d[3], const Cylinder& c)
{
  const double px = o[0] - c.x, py = o[1] - c.y;
  const double a = d[0] * d[0] + d[1] * d[1];
  if (a < 1e-12)
    return kNoHit;
  const double b = 2.0 * (px * d[0] + py * d[1]);
  const double cc = px * px + py * py - c.radius * c.radius;
  const double disc = b * b - 4.0 * a * cc;
  if (disc < 0.0)
    return kNoHit;
  const double t = (-b - std::sqrt(disc)) / (2.0 * a);
  if (t <= 1e-9)
    return kNoHit;
  const double z = o[2] + t * d[2];
  return (z >= c.base_z && z <= c.base_z + c.height) ? t : kNoHit;
}

inline Hit castRay(const Scene& s, const double o[3], const double d[3], double max_range)
{
  Hit h;
  if (s.ground && d[2] < -1e-9)
  {
    const double t = -o[2] / d[2];
    if (t > 0.0)
      h = { t, Hit::kGround, -1 };
  }
  for (size_t i = 0; i < s.boxes.size(); ++i)
  {
    const double t = rayBox(o, d, s.boxes[i]);
    if (t < h.t)
      h = { t, Hit::kBox, static_cast<int>(i) };
  }
  for (size_t i = 0; i < s.cylinders.size(); ++i)
  {
    const double t = rayCylinder(o, d, s.cylinders[i]);
    if (t < h.t)
      h = { t, Hit::kCylinder, static_cast<int>(i) };
  }
  if (h.t > max_range)
    h = Hit();
  return h;
}

/*! A point with what it hit (for ground truth). */
struct LabelledPoint
{
  pcl::PointXYZ p;
  Hit hit;
  pcl::PointXYZ exact;  //!< the noise-free hit point
};

/*!
 * A spinning 64-channel lidar (HDL-64-like: elevation -24.8..+2 deg, azimuth step 0.2 deg,
 * about 115k rays) at `origin`, range noise sigma_m from a fixed seed. Returns hits only.
 */
inline std::vector<LabelledPoint> spinningLidar(const Scene& s, const double origin[3], double azimuth_step_deg = 0.2,
                                                int channels = 64, double max_range = 60.0, double sigma_m = 0.02,
                                                unsigned seed = 7)
{
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, sigma_m);
  std::vector<LabelledPoint> out;
  const int steps = static_cast<int>(std::lround(360.0 / azimuth_step_deg));
  out.reserve(static_cast<size_t>(steps) * channels);
  for (int k = 0; k < steps; ++k)
  {
    const double az = (-180.0 + k * azimuth_step_deg) * M_PI / 180.0;
    for (int c = 0; c < channels; ++c)
    {
      const double el = (-24.8 + c * (26.8 / (channels - 1))) * M_PI / 180.0;
      const double d[3] = { std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el) };
      const Hit h = castRay(s, origin, d, max_range);
      if (h.kind == Hit::kNone)
        continue;
      const double r = h.t + (sigma_m > 0.0 ? noise(rng) : 0.0);
      LabelledPoint lp;
      lp.hit = h;
      lp.p = pcl::PointXYZ(origin[0] + r * d[0], origin[1] + r * d[1], origin[2] + r * d[2]);
      lp.exact = pcl::PointXYZ(origin[0] + h.t * d[0], origin[1] + h.t * d[1], origin[2] + h.t * d[2]);
      out.push_back(lp);
    }
  }
  return out;
}

/*!
 * A depth camera (pinhole, cols x rows rays over the given field of view) at `origin` looking
 * along yaw (rad, about z) with pitch (rad, positive up); points in the world frame.
 */
inline std::vector<LabelledPoint> depthCamera(const Scene& s, const double origin[3], double yaw, double pitch,
                                              int cols = 80, int rows = 60, double hfov_deg = 69.0,
                                              double vfov_deg = 42.0, double max_range = 5.0)
{
  std::vector<LabelledPoint> out;
  const double th = std::tan(hfov_deg * M_PI / 360.0), tv = std::tan(vfov_deg * M_PI / 360.0);
  const double cy = std::cos(yaw), sy = std::sin(yaw), cp = std::cos(pitch), sp = std::sin(pitch);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c)
    {
      // Camera ray in a forward(x)-left(y)-up(z) frame, then pitch and yaw.
      const double u = th * (1.0 - 2.0 * (c + 0.5) / cols), v = tv * (1.0 - 2.0 * (r + 0.5) / rows);
      double f[3] = { 1.0, u, v };
      const double n = std::sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2]);
      for (double& x : f)
        x /= n;
      const double px = cp * f[0] - sp * f[2], pz = sp * f[0] + cp * f[2];
      const double d[3] = { cy * px - sy * f[1], sy * px + cy * f[1], pz };
      const Hit h = castRay(s, origin, d, max_range);
      if (h.kind == Hit::kNone)
        continue;
      LabelledPoint lp;
      lp.hit = h;
      lp.p = lp.exact = pcl::PointXYZ(origin[0] + h.t * d[0], origin[1] + h.t * d[1], origin[2] + h.t * d[2]);
      out.push_back(lp);
    }
  return out;
}

inline pcl::PointCloud<pcl::PointXYZ> toCloud(const std::vector<LabelledPoint>& points)
{
  pcl::PointCloud<pcl::PointXYZ> cloud;
  cloud.reserve(points.size());
  for (const auto& lp : points)
    cloud.push_back(lp.p);
  return cloud;
}

/*!
 * The paper's street scene: a road (ground z = 0) with a 0.12 m kerb and pavement from y = 4 m,
 * a building wall behind it, two standing and two walking pedestrians (cylinders), and a parked
 * car (box) on the road.
 */
inline Scene streetScene()
{
  Scene s;
  s.boxes.push_back({ -40.0, 4.0, 0.0, 40.0, 8.0, 0.12 });   // pavement behind the kerb
  s.boxes.push_back({ -40.0, 8.0, 0.0, 40.0, 8.5, 4.0 });    // building wall
  s.boxes.push_back({ 6.0, -3.5, 0.0, 10.5, -1.7, 1.5 });    // parked car
  s.cylinders.push_back({ 3.0, 2.0, 0.25, 1.75 });            // on the crossing
  s.cylinders.push_back({ -4.0, 1.0, 0.25, 1.70 });
  s.cylinders.push_back({ 2.0, 5.5, 0.25, 1.80, 0.12 });      // on the pavement
  s.cylinders.push_back({ -7.0, -5.0, 0.25, 1.60 });
  return s;
}

}  // namespace synthetic
