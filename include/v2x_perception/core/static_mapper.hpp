#pragma once

// STL
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

// Eigen
#include <Eigen/Core>

// PCL
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

// OctoMap
#include <octomap/OcTree.h>

// v2x_perception
#include "v2x_perception/core/grid_geometry.hpp"

namespace v2x_perception
{
struct StaticMapperParams
{
  double resolution_m = 0.05;           //!< voxel edge [m]
  double max_range_m = 5.0;             //!< rays are cut here (depth camera range) [m]; <= 0: unlimited
  double hit_probability = 0.7;         //!< inverse sensor model, occupied end point
  double miss_probability = 0.4;        //!< inverse sensor model, free cells along the ray
  double clamping_min_probability = 0.12;
  double clamping_max_probability = 0.97;
  double occupied_threshold = 0.5;      //!< voxels above it count as occupied
  double projection_min_z_m = 0.1;      //!< 2D grid: height band of the voxels projected [m]
  double projection_max_z_m = 2.0;
  double cloud_map_leaf_m = 0.05;       //!< voxel filter of the accumulated point cloud map [m]

  std::string validate() const;
};

/*! One occupied leaf of the octree (centre, edge, occupancy probability). */
struct OccupiedVoxel
{
  float x = 0.f, y = 0.f, z = 0.f;  //!< centre [m], map frame
  float size_m = 0.f;               //!< edge [m]; larger than the resolution for pruned leaves
  float probability = 0.f;
};

/*!
 * The paper's static environment map (its Fig. 4) from depth point clouds, in three
 * representations: an OctoMap (3D probabilistic occupancy, ray-cast insertion with clamping),
 * a 2D binary grid projected from the voxels in a height band (Gmapping values, usable as the
 * static layer of the dynamic grid), and a voxel-filtered point cloud map.
 */
class StaticMapper
{
public:
  using Cloud = pcl::PointCloud<pcl::PointXYZ>;

  /*! @throws std::invalid_argument on invalid parameters. */
  explicit StaticMapper(const StaticMapperParams& params);

  /*!
   * Inserts a cloud given in the map frame, measured from sensor_origin (map frame): free space
   * along every ray, occupied at its end point (rays longer than max_range_m only clear).
   * Non-finite points are skipped. Returns the number of points inserted.
   */
  size_t insert(const Cloud& cloud_in_map, const Eigen::Vector3f& sensor_origin);

  /*!
   * 2D binary grid of the voxels within [projection_min_z_m, projection_max_z_m]: 100 where any is
   * occupied, 0 where some are known free and none occupied, -1 elsewhere. The geometry covers the
   * known part of the map at the octree's resolution.
   * @return false if the map is empty.
   */
  bool project2D(GridGeometry& geometry, std::vector<int8_t>& cells) const;

  std::vector<OccupiedVoxel> occupiedVoxels() const;
  const Cloud& cloudMap() const { return cloud_map_; }
  const octomap::OcTree& tree() const { return *tree_; }
  size_t insertedClouds() const { return inserted_clouds_; }

  /*!
   * Saves the octree: ".bt" = binary (max-likelihood occupancy, compact), ".ot" = full
   * probabilities. Returns an empty string or the error.
   */
  std::string save(const std::string& path) const;
  /*! Replaces the map by a saved .bt/.ot octree (the point cloud map is cleared). */
  std::string load(const std::string& path);
  void clear();

private:
  void configureTree(octomap::OcTree& tree) const;

  StaticMapperParams params_;
  std::unique_ptr<octomap::OcTree> tree_;
  Cloud cloud_map_;
  size_t inserted_clouds_ = 0;
};

/*!
 * Writes a 2D grid as map_server does (a trinary PGM: 0 black occupied, 254 white free,
 * 205 grey unknown, row 0 = top; plus the YAML with resolution and origin), so the static map
 * can be served by map_server or loaded as a prior. Returns an empty string or the error.
 */
std::string saveMapServerFiles(const std::string& pgm_path, const std::string& yaml_path,
                               const GridGeometry& geometry, const std::vector<int8_t>& cells);

}  // namespace v2x_perception
