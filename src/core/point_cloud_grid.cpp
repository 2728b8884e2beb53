#include "v2x_perception/core/point_cloud_grid.hpp"

// STL
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

// PCL
#include <pcl/ModelCoefficients.h>
#include <pcl/PointIndices.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/segmentation/sac_segmentation.h>

// v2x_perception
#include "v2x_perception/core/probability_bands.hpp"
#include "v2x_perception/core/ray_traversal.hpp"

namespace v2x_perception
{
namespace
{
constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr double kTwoPi = 2.0 * M_PI;
constexpr size_t kMaxPlaneCandidates = 5000;
}  // namespace

std::string PointCloudGridParams::validate() const
{
  if (!(ground_tolerance_m >= 0.0))
    return "ground_tolerance_m must be >= 0";
  if (!(plane_search_band_m > 0.0))
    return "plane_search_band_m must be > 0";
  if (!(plane_max_tilt_deg >= 0.0 && plane_max_tilt_deg < 90.0))
    return "plane_max_tilt_deg must be in [0, 90)";
  if (plane_max_iterations < 1)
    return "plane_max_iterations must be >= 1";
  if (!(min_obstacle_height_m >= ground_tolerance_m))
    return "min_obstacle_height_m must be >= ground_tolerance_m";
  if (!(max_obstacle_height_m > min_obstacle_height_m))
    return "max_obstacle_height_m must be > min_obstacle_height_m";
  if (!(voxel_leaf_m >= 0.0))
    return "voxel_leaf_m must be >= 0";
  if (!(max_range_m > 0.0))
    return "max_range_m must be > 0";
  if (min_points_per_cell < 1 || min_points_per_cell > 65535)
    return "min_points_per_cell must be in [1, 65535]";
  if (!(free_space_bin_deg > 0.0 && free_space_bin_deg <= 10.0))
    return "free_space_bin_deg must be in (0, 10]";
  return "";
}

size_t SyntheticScanParams::beamCount() const
{
  return static_cast<size_t>(std::lround((angle_max_rad - angle_min_rad) / angle_increment_rad)) + 1;
}

std::string SyntheticScanParams::validate() const
{
  if (!(angle_increment_rad > 0.0))
    return "scan_angle_increment_rad must be > 0";
  if (!(angle_max_rad > angle_min_rad) || angle_max_rad - angle_min_rad > kTwoPi + 1e-9)
    return "scan angles must satisfy angle_min < angle_max <= angle_min + 2 pi";
  if (!(range_min_m >= 0.0 && range_max_m > range_min_m))
    return "scan ranges must satisfy 0 <= range_min < range_max";
  if (beamCount() > 100000)
    return "scan has more than 100000 beams";
  return "";
}

PointCloudGridBuilder::PointCloudGridBuilder(const GridGeometry& geometry, const PointCloudGridParams& params)
  : params_(params)
{
  const std::string invalid = params.validate();
  if (!invalid.empty())
    throw std::invalid_argument("point cloud grid: " + invalid);
  setGeometry(geometry);
  const size_t bins = static_cast<size_t>(std::ceil(360.0 / params_.free_space_bin_deg));
  free_range_.assign(bins, 0.f);
  obstacle_range_.assign(bins, kInf);
}

void PointCloudGridBuilder::setGeometry(const GridGeometry& geometry)
{
  if (!geometry.valid())
    throw std::invalid_argument("point cloud grid: invalid grid geometry");
  geometry_ = geometry;
  binary_.assign(geometry_.size(), ProbabilityBands::kUnknown);
  obstacle_counts_.assign(geometry_.size(), 0);
}

const PointCloudGridStats& PointCloudGridBuilder::build(const Cloud& cloud, const Eigen::Vector3f& origin)
{
  stats_ = PointCloudGridStats();
  stats_.input_points = cloud.size();

  // Finite, in range, and not far above the obstacle band (which also bounds the voxel grid's
  // index range: PCL refuses leaf sizes whose index would overflow 32 bits).
  const float max_range2 = static_cast<float>(params_.max_range_m * params_.max_range_m);
  const float z_max = static_cast<float>(params_.ground_height_m + params_.max_obstacle_height_m +
                                         params_.plane_search_band_m);
  valid_.clear();
  valid_.reserve(cloud.size());
  for (const auto& p : cloud)
  {
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
    {
      ++stats_.invalid_points;
      continue;
    }
    const float dx = p.x - origin.x(), dy = p.y - origin.y();
    if (dx * dx + dy * dy > max_range2)
    {
      ++stats_.invalid_points;
      continue;
    }
    if (p.z > z_max)
    {
      ++stats_.high_points;
      continue;
    }
    valid_.push_back(p);
  }
  valid_.width = static_cast<uint32_t>(valid_.size());
  valid_.height = 1;
  valid_.is_dense = true;

  classify(valid_, origin);

  // Voxel filter of the obstacles (the published cloud and the cells; with a leaf of at most the
  // resolution, min_points_per_cell counts distinct heights of a column). Free space and the
  // scan use every point: centroids of near voxels would leave angular gaps.
  if (params_.voxel_leaf_m > 0.0 && !obstacles_raw_.empty())
  {
    pcl::VoxelGrid<pcl::PointXYZ> voxel;
    const float leaf = static_cast<float>(params_.voxel_leaf_m);
    voxel.setLeafSize(leaf, leaf, leaf);
    voxel.setInputCloud(obstacles_raw_.makeShared());
    voxel.filter(obstacles_);
  }
  else
    obstacles_ = obstacles_raw_;
  stats_.filtered_points = obstacles_.size();
  for (const auto& p : obstacles_)
  {
    const CellIndex c = geometry_.cellOf(p.x, p.y);
    if (geometry_.contains(c))
    {
      uint16_t& n = obstacle_counts_[geometry_.linear(c)];
      if (n < 65535)
        ++n;
    }
  }
  traceFreeSpace(origin);
  return stats_;
}

void PointCloudGridBuilder::classify(const Cloud& points, const Eigen::Vector3f& origin)
{
  // Ground model: signed height above a plane (normalised, normal up).
  Eigen::Vector4f plane(0.f, 0.f, 1.f, static_cast<float>(-params_.ground_height_m));
  if (params_.ground_removal == GroundRemoval::kPlaneFit)
  {
    // A strided subset of the candidates is plenty for RANSAC and bounds its cost.
    auto candidates = std::make_shared<Cloud>();
    const float band = static_cast<float>(params_.plane_search_band_m);
    size_t in_band = 0;
    for (const auto& p : points)
      in_band += std::abs(p.z - static_cast<float>(params_.ground_height_m)) < band;
    const size_t stride = std::max<size_t>(1, in_band / kMaxPlaneCandidates);
    size_t k = 0;
    for (const auto& p : points)
      if (std::abs(p.z - static_cast<float>(params_.ground_height_m)) < band && k++ % stride == 0)
        candidates->push_back(p);
    if (candidates->size() >= 3)
    {
      pcl::SACSegmentation<pcl::PointXYZ> seg;  // not randomly seeded: the same cloud, the same plane
      seg.setOptimizeCoefficients(true);
      seg.setModelType(pcl::SACMODEL_PERPENDICULAR_PLANE);
      seg.setMethodType(pcl::SAC_RANSAC);
      seg.setAxis(Eigen::Vector3f::UnitZ());
      seg.setEpsAngle(params_.plane_max_tilt_deg * M_PI / 180.0);
      seg.setDistanceThreshold(params_.ground_tolerance_m);
      seg.setMaxIterations(params_.plane_max_iterations);
      seg.setInputCloud(candidates);
      pcl::PointIndices inliers;
      pcl::ModelCoefficients coefficients;
      seg.segment(inliers, coefficients);
      if (coefficients.values.size() == 4 && inliers.indices.size() >= 3)
      {
        Eigen::Vector4f c(coefficients.values[0], coefficients.values[1], coefficients.values[2],
                          coefficients.values[3]);
        const float n = c.head<3>().norm();
        if (n > 0.f && std::isfinite(n))
        {
          c /= (c[2] < 0.f ? -n : n);
          plane = c;
          stats_.plane_found = true;
        }
      }
    }
  }
  stats_.ground_plane = plane;

  std::fill(binary_.begin(), binary_.end(), ProbabilityBands::kUnknown);
  std::fill(obstacle_counts_.begin(), obstacle_counts_.end(), 0);
  std::fill(free_range_.begin(), free_range_.end(), 0.f);
  std::fill(obstacle_range_.begin(), obstacle_range_.end(), kInf);
  obstacles_raw_.clear();

  const float ground_tol = static_cast<float>(params_.ground_tolerance_m);
  const float min_h = static_cast<float>(params_.min_obstacle_height_m);
  const float max_h = static_cast<float>(params_.max_obstacle_height_m);
  const float bin_scale = static_cast<float>(free_range_.size() / kTwoPi);
  const int last_bin = static_cast<int>(free_range_.size()) - 1;
  for (const auto& p : points)
  {
    const float h = plane[0] * p.x + plane[1] * p.y + plane[2] * p.z + plane[3];
    if (h > max_h)
    {
      ++stats_.high_points;
      continue;
    }
    const float dx = p.x - origin.x(), dy = p.y - origin.y();
    const float range = std::sqrt(dx * dx + dy * dy);
    const int bin = std::min(static_cast<int>((std::atan2(dy, dx) + static_cast<float>(M_PI)) * bin_scale), last_bin);
    if (h < min_h)
    {
      ++(h < ground_tol ? stats_.ground_points : stats_.low_points);
      free_range_[bin] = std::max(free_range_[bin], range);
      continue;
    }
    ++stats_.obstacle_points;
    obstacles_raw_.push_back(p);
    obstacle_range_[bin] = std::min(obstacle_range_[bin], range);
  }
  obstacles_raw_.width = static_cast<uint32_t>(obstacles_raw_.size());
  obstacles_raw_.height = 1;
  obstacles_raw_.is_dense = true;
}

void PointCloudGridBuilder::traceFreeSpace(const Eigen::Vector3f& origin)
{
  if (params_.trace_free_space)
  {
    const double gx0 = geometry_.toGridX(origin.x()), gy0 = geometry_.toGridY(origin.y());
    const double bin_rad = kTwoPi / static_cast<double>(free_range_.size());
    const int w = geometry_.width, h = geometry_.height;
    int8_t* cells = binary_.data();
    for (size_t b = 0; b < free_range_.size(); ++b)
    {
      // The beams crossed free space up to the first obstacle, or up to the farthest ground return.
      const bool blocked = std::isfinite(obstacle_range_[b]);
      const double range = blocked ? obstacle_range_[b] : free_range_[b];
      if (!(range > 0.0))
        continue;
      const double angle = -M_PI + (static_cast<double>(b) + 0.5) * bin_rad;
      const double r_cells = range / geometry_.resolution_m;
      traverseRay(gx0, gy0, gx0 + r_cells * std::cos(angle), gy0 + r_cells * std::sin(angle), w, h,
                  [&](int cx, int cy, bool is_last) {
                    if (!(blocked && is_last))
                      cells[static_cast<size_t>(cy) * w + cx] = ProbabilityBands::kFree;
                    return true;
                  });
    }
  }
  const uint16_t min_points = static_cast<uint16_t>(params_.min_points_per_cell);
  for (size_t i = 0; i < binary_.size(); ++i)
    if (obstacle_counts_[i] >= min_points)
      binary_[i] = ProbabilityBands::kCertain;
}

void PointCloudGridBuilder::syntheticScan(const SyntheticScanParams& scan, const Eigen::Affine3f& grid_to_sensor,
                                          std::vector<float>& ranges) const
{
  const size_t count = scan.beamCount();
  ranges.assign(count, kInf);
  const double inv_inc = 1.0 / scan.angle_increment_rad;
  for (const auto& p : obstacles_raw_)
  {
    const Eigen::Vector3f q = grid_to_sensor * p.getVector3fMap();
    const double r = std::hypot(q.x(), q.y());
    if (r < scan.range_min_m || r > scan.range_max_m)
      continue;
    double a = std::atan2(q.y(), q.x());
    long beam = std::lround((a - scan.angle_min_rad) * inv_inc);
    if (beam < 0 || beam >= static_cast<long>(count))
    {
      a += (a < scan.angle_min_rad) ? kTwoPi : -kTwoPi;
      beam = std::lround((a - scan.angle_min_rad) * inv_inc);
      if (beam < 0 || beam >= static_cast<long>(count))
        continue;
    }
    ranges[beam] = std::min(ranges[beam], static_cast<float>(r));
  }
}

}  // namespace v2x_perception
