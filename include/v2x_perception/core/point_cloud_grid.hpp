#pragma once

// STL
#include <cstdint>
#include <string>
#include <vector>

// Eigen
#include <Eigen/Core>

// PCL
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

// v2x_perception
#include "v2x_perception/core/grid_geometry.hpp"

namespace v2x_perception
{
enum class GroundRemoval
{
  kHeightBand,  //!< ground = points below ground_height_m + ground_tolerance_m
  kPlaneFit,    //!< ground = inliers of a RANSAC plane near the expected ground height
};

struct PointCloudGridParams
{
  GroundRemoval ground_removal = GroundRemoval::kPlaneFit;
  double ground_height_m = 0.0;         //!< expected ground height in the grid frame [m]
  double ground_tolerance_m = 0.1;      //!< points within this of the ground (height or plane) are ground [m]
  double plane_search_band_m = 0.4;     //!< plane fit: candidates lie within this of ground_height_m [m]
  double plane_max_tilt_deg = 10.0;     //!< plane fit: the plane normal is within this of the grid's z axis
  int plane_max_iterations = 200;       //!< RANSAC iterations (fixed seed: deterministic)
  double min_obstacle_height_m = 0.2;   //!< obstacle band above the ground [m]; lower points (kerbs) are free
  double max_obstacle_height_m = 2.0;   //!< points higher than this (canopies, bridges) are ignored [m]
  double voxel_leaf_m = 0.05;           //!< obstacle voxel filter edge [m] (at most the resolution); 0 = off
  double max_range_m = 60.0;            //!< points farther (horizontally) from the sensor are dropped [m]
  int min_points_per_cell = 1;          //!< obstacle points a cell needs to be occupied
  bool trace_free_space = true;         //!< mark the cells between the sensor and its ground returns free
  double free_space_bin_deg = 0.1;      //!< azimuth bin of the free-space trace [deg]

  /*! Empty if valid, else what is wrong (names the parameter). */
  std::string validate() const;
};

/*! Horizontal scan geometry of the synthetic LaserScan (angles in the sensor frame). */
struct SyntheticScanParams
{
  double angle_min_rad = -M_PI;
  double angle_max_rad = M_PI;
  double angle_increment_rad = M_PI / 360.0;  //!< 0.5 deg
  double range_min_m = 0.1;
  double range_max_m = 60.0;

  size_t beamCount() const;
  std::string validate() const;
};

/*! What a build did with the points. */
struct PointCloudGridStats
{
  size_t input_points = 0;
  size_t invalid_points = 0;   //!< NaN/inf or beyond max_range_m
  size_t filtered_points = 0;  //!< obstacle points after the voxel filter
  size_t ground_points = 0;
  size_t low_points = 0;       //!< above the ground but below the obstacle band (kerbs): free
  size_t obstacle_points = 0;
  size_t high_points = 0;      //!< above the obstacle band: ignored
  bool plane_found = false;
  Eigen::Vector4f ground_plane = Eigen::Vector4f(0.f, 0.f, 1.f, 0.f);  //!< a x + b y + c z + d = 0, c > 0
};

/*!
 * 3D lidar point cloud -> 2D binary occupancy grid (Gmapping values 100 / 0 / -1), the paper's
 * software-in-the-loop path (its Fig. 3): ground removal (height band or a RANSAC plane), an
 * obstacle height band above the ground, a voxel filter of the obstacles, projection to cells,
 * and free space traced from the sensor to its ground returns in azimuth bins, stopping at the
 * first obstacle.
 * It also renders the obstacle points as a horizontal LaserScan, so the 2D probabilistic grid
 * runs unchanged on 3D lidar. Assumes a sensor mounted level in the grid frame (roll, pitch
 * small) for the scan; the grid itself works with any mount.
 */
class PointCloudGridBuilder
{
public:
  using Cloud = pcl::PointCloud<pcl::PointXYZ>;

  /*! @throws std::invalid_argument on invalid geometry or parameters. */
  PointCloudGridBuilder(const GridGeometry& geometry, const PointCloudGridParams& params);

  /*! Moves the grid (the rolling window follows the sensor). Cells are rebuilt on every cloud. */
  void setGeometry(const GridGeometry& geometry);
  const GridGeometry& geometry() const { return geometry_; }

  /*!
   * Builds the grid from one cloud given in the grid frame, taken from sensor_origin (grid frame).
   * Non-finite points are skipped. Returns the statistics of this build.
   */
  const PointCloudGridStats& build(const Cloud& cloud_in_grid, const Eigen::Vector3f& sensor_origin);

  /*! Gmapping-style grid of the last build: 100 occupied, 0 free, -1 unknown. */
  const std::vector<int8_t>& binary() const { return binary_; }
  /*! The obstacle points of the last build (voxel-filtered, grid frame). */
  const Cloud& obstacles() const { return obstacles_; }
  const PointCloudGridStats& stats() const { return stats_; }

  /*!
   * The last build's obstacles as a horizontal scan about the sensor: the nearest obstacle per
   * beam, +inf where the beam saw no obstacle (REP 117). grid_to_sensor maps grid coordinates into
   * the sensor frame, whose x axis is angle 0.
   */
  void syntheticScan(const SyntheticScanParams& scan, const Eigen::Affine3f& grid_to_sensor,
                     std::vector<float>& ranges) const;

private:
  void classify(const Cloud& points, const Eigen::Vector3f& origin);
  void traceFreeSpace(const Eigen::Vector3f& origin);

  GridGeometry geometry_;
  PointCloudGridParams params_;
  PointCloudGridStats stats_;
  std::vector<int8_t> binary_;
  std::vector<uint16_t> obstacle_counts_;
  std::vector<float> free_range_;      //!< per azimuth bin: farthest ground return [m]
  std::vector<float> obstacle_range_;  //!< per azimuth bin: nearest obstacle [m]
  Cloud valid_, obstacles_raw_, obstacles_;
};

}  // namespace v2x_perception
