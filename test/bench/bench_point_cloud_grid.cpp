// make bench: one 64-beam lidar revolution (about 112k points, the street of the gtests) to the
// binary grid + synthetic scan, 800 x 800 cells at 0.05 m; and, as the reference measured in the
// same run, a single pcl::VoxelGrid pass over the same cloud (the first step of most PCL pipelines).
// A 10 Hz lidar leaves 100 ms per revolution.
#include <benchmark/benchmark.h>

#include <pcl/filters/voxel_grid.h>

#include "../core/synthetic_3d_scene.hpp"
#include "v2x_perception/core/point_cloud_grid.hpp"

using namespace v2x_perception;

namespace
{
const pcl::PointCloud<pcl::PointXYZ>& streetCloud()
{
  static const double origin[3] = { 0.0, 0.0, 1.8 };
  static const auto cloud = synthetic::toCloud(synthetic::spinningLidar(synthetic::streetScene(), origin));
  return cloud;
}

GridGeometry grid()
{
  GridGeometry g;
  g.width = g.height = 800;
  g.origin_x_m = g.origin_y_m = -20.0;
  return g;
}
}  // namespace

static void BM_PointCloudToGrid(benchmark::State& state)
{
  PointCloudGridParams p;
  p.ground_removal = state.range(0) ? GroundRemoval::kPlaneFit : GroundRemoval::kHeightBand;
  PointCloudGridBuilder builder(grid(), p);
  const auto& cloud = streetCloud();
  const Eigen::Affine3f grid_to_sensor(Eigen::Translation3f(0.f, 0.f, -1.8f));
  SyntheticScanParams scan;
  scan.angle_max_rad = M_PI - scan.angle_increment_rad;
  std::vector<float> ranges;
  for (auto _ : state)
  {
    builder.build(cloud, Eigen::Vector3f(0.f, 0.f, 1.8f));
    builder.syntheticScan(scan, grid_to_sensor, ranges);
    benchmark::DoNotOptimize(builder.binary().data());
    benchmark::DoNotOptimize(ranges.data());
  }
  state.counters["points"] = static_cast<double>(cloud.size());
}
// Arg: 1 = RANSAC plane fit, 0 = height band.
BENCHMARK(BM_PointCloudToGrid)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond)->Repetitions(5)
    ->ReportAggregatesOnly(true);

static void BM_PclVoxelGridReference(benchmark::State& state)
{
  const auto cloud = streetCloud().makeShared();
  pcl::PointCloud<pcl::PointXYZ> out;
  for (auto _ : state)
  {
    pcl::VoxelGrid<pcl::PointXYZ> voxel;
    voxel.setLeafSize(0.05f, 0.05f, 0.05f);
    voxel.setInputCloud(cloud);
    voxel.filter(out);
    benchmark::DoNotOptimize(out.data());
  }
}
BENCHMARK(BM_PclVoxelGridReference)->Unit(benchmark::kMillisecond)->Repetitions(5)->ReportAggregatesOnly(true);

BENCHMARK_MAIN();
