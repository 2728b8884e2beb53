// make bench: OctoMap insertion rate of the static mapper (depth-camera clouds of the room of the
// gtests, 80 x 60 rays, 0.05 m voxels, rays cut at 7 m), as points per second, next to the bare
// octomap::OcTree::insertPointCloud of the same clouds (the reference, same run): the difference is
// the point cloud map (voxel filter) and the bookkeeping.
#include <benchmark/benchmark.h>

#include <octomap/OcTree.h>

#include "../core/synthetic_3d_scene.hpp"
#include "v2x_perception/core/static_mapper.hpp"

using namespace v2x_perception;

namespace
{
struct View
{
  double origin[3];
  double yaw, pitch;
};

std::vector<std::pair<pcl::PointCloud<pcl::PointXYZ>, Eigen::Vector3f>> roomClouds(int cols, int rows)
{
  synthetic::Scene s;
  s.boxes = { { -0.1, -0.1, 0.0, 6.1, 0.0, 2.5 }, { -0.1, 4.0, 0.0, 6.1, 4.1, 2.5 }, { -0.1, 0.0, 0.0, 0.0, 4.0, 2.5 },
              { 6.0, 0.0, 0.0, 6.1, 4.0, 2.5 }, { 2.5, 1.7, 0.0, 3.5, 2.3, 0.75 } };
  const View views[] = { { { 0.5, 2.0, 1.0 }, 0.0, -0.25 }, { { 5.5, 2.0, 1.0 }, M_PI, -0.25 },
                         { { 3.0, 0.4, 1.0 }, M_PI / 2, -0.25 }, { { 3.0, 3.6, 1.0 }, -M_PI / 2, -0.25 } };
  std::vector<std::pair<pcl::PointCloud<pcl::PointXYZ>, Eigen::Vector3f>> out;
  for (const View& v : views)
    out.emplace_back(synthetic::toCloud(synthetic::depthCamera(s, v.origin, v.yaw, v.pitch, cols, rows, 69.0, 42.0, 7.0)),
                     Eigen::Vector3f(v.origin[0], v.origin[1], v.origin[2]));
  return out;
}
}  // namespace

static void BM_StaticMapperInsert(benchmark::State& state)
{
  const auto clouds = roomClouds(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  size_t points = 0;
  for (auto _ : state)
  {
    StaticMapperParams p;
    p.max_range_m = 7.0;
    StaticMapper mapper(p);
    for (const auto& c : clouds)
      points += mapper.insert(c.first, c.second);
    benchmark::DoNotOptimize(mapper.tree().size());
  }
  state.counters["points_per_s"] = benchmark::Counter(static_cast<double>(points), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_StaticMapperInsert)->Args({ 80, 60 })->Args({ 160, 120 })->Unit(benchmark::kMillisecond)
    ->Repetitions(3)->ReportAggregatesOnly(true);

static void BM_OctomapInsertReference(benchmark::State& state)
{
  const auto clouds = roomClouds(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  std::vector<octomap::Pointcloud> scans(clouds.size());
  size_t points = 0;
  for (size_t i = 0; i < clouds.size(); ++i)
    for (const auto& p : clouds[i].first)
      scans[i].push_back(p.x, p.y, p.z);
  for (auto _ : state)
  {
    octomap::OcTree tree(0.05);
    for (size_t i = 0; i < clouds.size(); ++i)
    {
      const auto& o = clouds[i].second;
      tree.insertPointCloud(scans[i], octomap::point3d(o.x(), o.y(), o.z()), 7.0, /*lazy_eval=*/false,
                            /*discretize=*/true);
      points += scans[i].size();
    }
    benchmark::DoNotOptimize(tree.size());
  }
  state.counters["points_per_s"] = benchmark::Counter(static_cast<double>(points), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_OctomapInsertReference)->Args({ 80, 60 })->Args({ 160, 120 })->Unit(benchmark::kMillisecond)
    ->Repetitions(3)->ReportAggregatesOnly(true);

BENCHMARK_MAIN();
