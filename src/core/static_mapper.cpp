#include "v2x_perception/core/static_mapper.hpp"

// STL
#include <algorithm>
#include <cmath>
#include <fstream>
#include <stdexcept>

// PCL
#include <pcl/filters/voxel_grid.h>

// OctoMap
#include <octomap/AbstractOcTree.h>

// v2x_perception
#include "v2x_perception/core/probability_bands.hpp"

namespace v2x_perception
{
namespace
{
bool endsWith(const std::string& s, const std::string& suffix)
{
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}
}  // namespace

std::string StaticMapperParams::validate() const
{
  if (!(resolution_m > 0.0 && std::isfinite(resolution_m)))
    return "resolution_m must be > 0";
  if (!(hit_probability > 0.5 && hit_probability < 1.0))
    return "hit_probability must be in (0.5, 1)";
  if (!(miss_probability > 0.0 && miss_probability < 0.5))
    return "miss_probability must be in (0, 0.5)";
  if (!(clamping_min_probability > 0.0 && clamping_min_probability < clamping_max_probability &&
        clamping_max_probability < 1.0))
    return "clamping probabilities must satisfy 0 < min < max < 1";
  if (!(occupied_threshold > 0.0 && occupied_threshold < 1.0))
    return "occupied_threshold must be in (0, 1)";
  if (!(projection_max_z_m > projection_min_z_m))
    return "projection_max_z_m must be > projection_min_z_m";
  if (!(cloud_map_leaf_m >= 0.0))
    return "cloud_map_leaf_m must be >= 0";
  return "";
}

StaticMapper::StaticMapper(const StaticMapperParams& params) : params_(params)
{
  const std::string invalid = params.validate();
  if (!invalid.empty())
    throw std::invalid_argument("static mapper: " + invalid);
  clear();
}

void StaticMapper::configureTree(octomap::OcTree& tree) const
{
  tree.setProbHit(params_.hit_probability);
  tree.setProbMiss(params_.miss_probability);
  tree.setClampingThresMin(params_.clamping_min_probability);
  tree.setClampingThresMax(params_.clamping_max_probability);
  tree.setOccupancyThres(params_.occupied_threshold);
}

void StaticMapper::clear()
{
  tree_ = std::make_unique<octomap::OcTree>(params_.resolution_m);
  configureTree(*tree_);
  cloud_map_.clear();
  inserted_clouds_ = 0;
}

size_t StaticMapper::insert(const Cloud& cloud, const Eigen::Vector3f& origin)
{
  octomap::Pointcloud scan;
  scan.reserve(cloud.size());
  Cloud finite;
  finite.reserve(cloud.size());
  for (const auto& p : cloud)
  {
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
      continue;
    scan.push_back(p.x, p.y, p.z);
    finite.push_back(p);
  }
  if (scan.size() == 0)
    return 0;
  // discretize: one ray per end voxel, not per point (depth images hit each voxel many times);
  // lazy: inner nodes are updated once per cloud, not once per voxel update.
  tree_->insertPointCloud(scan, octomap::point3d(origin.x(), origin.y(), origin.z()), params_.max_range_m,
                          /*lazy_eval=*/true, /*discretize=*/true);
  tree_->updateInnerOccupancy();
  ++inserted_clouds_;

  if (params_.max_range_m > 0.0)
  {
    const float r2 = static_cast<float>(params_.max_range_m * params_.max_range_m);
    finite.erase(std::remove_if(finite.begin(), finite.end(),
                                [&](const pcl::PointXYZ& p) {
                                  return (p.getVector3fMap() - origin).squaredNorm() > r2;
                                }),
                 finite.end());
  }
  cloud_map_ += finite;
  if (params_.cloud_map_leaf_m > 0.0 && !cloud_map_.empty())
  {
    pcl::VoxelGrid<pcl::PointXYZ> voxel;
    const float leaf = static_cast<float>(params_.cloud_map_leaf_m);
    voxel.setLeafSize(leaf, leaf, leaf);
    voxel.setInputCloud(cloud_map_.makeShared());
    Cloud filtered;
    voxel.filter(filtered);
    cloud_map_.swap(filtered);
  }
  cloud_map_.width = static_cast<uint32_t>(cloud_map_.size());
  cloud_map_.height = 1;
  cloud_map_.is_dense = true;
  return scan.size();
}

bool StaticMapper::project2D(GridGeometry& g, std::vector<int8_t>& cells) const
{
  if (tree_->size() == 0)
    return false;
  double min_x, min_y, min_z, max_x, max_y, max_z;
  tree_->getMetricMin(min_x, min_y, min_z);
  tree_->getMetricMax(max_x, max_y, max_z);
  const double res = tree_->getResolution();
  g.resolution_m = res;
  g.origin_x_m = std::floor(min_x / res + 1e-6) * res;
  g.origin_y_m = std::floor(min_y / res + 1e-6) * res;
  g.width = std::max(1, static_cast<int>(std::ceil((max_x - g.origin_x_m) / res - 1e-6)));
  g.height = std::max(1, static_cast<int>(std::ceil((max_y - g.origin_y_m) / res - 1e-6)));
  cells.assign(g.size(), ProbabilityBands::kUnknown);

  for (auto it = tree_->begin_leafs(), end = tree_->end_leafs(); it != end; ++it)
  {
    const double half = 0.5 * it.getSize();
    const double z = it.getZ();
    if (z + half <= params_.projection_min_z_m || z - half >= params_.projection_max_z_m)
      continue;
    const int8_t value = tree_->isNodeOccupied(*it) ? ProbabilityBands::kCertain : ProbabilityBands::kFree;
    // A pruned leaf covers several cells.
    const int x0 = std::max(0, static_cast<int>(std::floor((it.getX() - half - g.origin_x_m) / res + 1e-6)));
    const int y0 = std::max(0, static_cast<int>(std::floor((it.getY() - half - g.origin_y_m) / res + 1e-6)));
    const int x1 = std::min(g.width, static_cast<int>(std::ceil((it.getX() + half - g.origin_x_m) / res - 1e-6)));
    const int y1 = std::min(g.height, static_cast<int>(std::ceil((it.getY() + half - g.origin_y_m) / res - 1e-6)));
    for (int y = y0; y < y1; ++y)
      for (int x = x0; x < x1; ++x)
      {
        int8_t& c = cells[g.linear(x, y)];
        if (c != ProbabilityBands::kCertain)
          c = value;
      }
  }
  return true;
}

std::vector<OccupiedVoxel> StaticMapper::occupiedVoxels() const
{
  std::vector<OccupiedVoxel> voxels;
  for (auto it = tree_->begin_leafs(), end = tree_->end_leafs(); it != end; ++it)
  {
    if (!tree_->isNodeOccupied(*it))
      continue;
    voxels.push_back({ static_cast<float>(it.getX()), static_cast<float>(it.getY()), static_cast<float>(it.getZ()),
                       static_cast<float>(it.getSize()), static_cast<float>(it->getOccupancy()) });
  }
  return voxels;
}

std::string StaticMapper::save(const std::string& path) const
{
  bool ok = false;
  if (endsWith(path, ".bt"))
    ok = tree_->writeBinaryConst(path);
  else if (endsWith(path, ".ot"))
    ok = tree_->write(path);
  else
    return "unknown map file extension (use .bt or .ot): " + path;
  return ok ? "" : "could not write " + path;
}

std::string StaticMapper::load(const std::string& path)
{
  std::unique_ptr<octomap::OcTree> tree;
  if (endsWith(path, ".bt"))
  {
    tree = std::make_unique<octomap::OcTree>(params_.resolution_m);
    if (!tree->readBinary(path))
      return "could not read binary octree " + path;
  }
  else if (endsWith(path, ".ot"))
  {
    std::unique_ptr<octomap::AbstractOcTree> abstract(octomap::AbstractOcTree::read(path));
    if (!abstract)
      return "could not read octree " + path;
    auto* octree = dynamic_cast<octomap::OcTree*>(abstract.get());
    if (!octree)
      return path + " holds a " + abstract->getTreeType() + ", not an OcTree";
    abstract.release();
    tree.reset(octree);
  }
  else
    return "unknown map file extension (use .bt or .ot): " + path;
  configureTree(*tree);
  tree_ = std::move(tree);
  cloud_map_.clear();
  inserted_clouds_ = 0;
  return "";
}

std::string saveMapServerFiles(const std::string& pgm_path, const std::string& yaml_path, const GridGeometry& g,
                               const std::vector<int8_t>& cells)
{
  if (!g.valid() || cells.size() != g.size())
    return "grid size does not match its geometry";
  std::ofstream pgm(pgm_path, std::ios::binary);
  if (!pgm)
    return "could not write " + pgm_path;
  pgm << "P5\n# v2x_perception static map\n" << g.width << " " << g.height << "\n255\n";
  std::vector<unsigned char> row(static_cast<size_t>(g.width));
  for (int y = g.height - 1; y >= 0; --y)
  {
    for (int x = 0; x < g.width; ++x)
    {
      const int8_t c = cells[g.linear(x, y)];
      row[x] = c == ProbabilityBands::kCertain ? 0 : (c == ProbabilityBands::kFree ? 254 : 205);
    }
    pgm.write(reinterpret_cast<const char*>(row.data()), static_cast<std::streamsize>(row.size()));
  }
  if (!pgm)
    return "could not write " + pgm_path;
  std::ofstream yaml(yaml_path);
  if (!yaml)
    return "could not write " + yaml_path;
  const size_t slash = pgm_path.find_last_of('/');
  yaml << "image: " << (slash == std::string::npos ? pgm_path : pgm_path.substr(slash + 1)) << "\n"
       << "resolution: " << g.resolution_m << "\n"
       << "origin: [" << g.origin_x_m << ", " << g.origin_y_m << ", 0.0]\n"
       << "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n";
  return yaml ? "" : "could not write " + yaml_path;
}

}  // namespace v2x_perception
