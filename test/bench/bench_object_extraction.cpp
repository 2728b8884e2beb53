// make bench: object extraction (issue 16) on a 400 x 400 dynamic layer at 0.05 m with 10
// pedestrians' near-side arcs (discs of 0.25 m seen by a lidar at the window's centre, 0.5 deg
// beams, 2-9 m away), with the arcs completed to whole discs (sensor position known) and, as the
// reference in the same run, as seen (object_radius_m 0: the connected components alone).
#include <benchmark/benchmark.h>

#include <cmath>
#include <random>

#include "v2x_perception/core/object_extractor.hpp"
#include "../core/lidar_arc.hpp"

using namespace v2x_perception;

namespace
{
GridGeometry window()
{
  GridGeometry g;
  g.resolution_m = 0.05;
  g.width = g.height = 400;
  g.origin_x_m = g.origin_y_m = -10.0;
  return g;
}

std::vector<float> arcs(const GridGeometry& g, const Eigen::Vector2d& sensor)
{
  std::vector<float> p(g.size(), 0.0f);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> dist(2.0, 9.0), bearing(-M_PI, M_PI);
  for (int k = 0; k < 10; ++k)
  {
    const double b = bearing(rng), d = dist(rng);
    testing::addLidarArc(g, sensor, sensor + d * Eigen::Vector2d(std::cos(b), std::sin(b)), 0.25, p);
  }
  return p;
}
}  // namespace

static void BM_ObjectExtraction(benchmark::State& state)
{
  const GridGeometry g = window();
  const Eigen::Vector2d sensor(0.0, 0.0);
  const std::vector<float> p = arcs(g, sensor);
  ObjectExtractorParams params;
  if (!state.range(0))
    params.object_radius_m = 0.0;
  const ObjectExtractor extractor(params);
  size_t completed = 0, objects = 0;
  for (auto _ : state)
  {
    const std::vector<DetectedObject> found = extractor.extract(g, p, &sensor);
    objects = found.size();
    completed = 0;
    for (const DetectedObject& o : found)
      completed += o.completed;
    benchmark::DoNotOptimize(found.data());
  }
  state.counters["objects"] = static_cast<double>(objects);
  state.counters["completed"] = static_cast<double>(completed);
}
// arg: completion on (1) or the cells as seen (0, the reference)
BENCHMARK(BM_ObjectExtraction)->Arg(1)->Arg(0)->Repetitions(5)->ReportAggregatesOnly(true)->Unit(benchmark::kMicrosecond);

BENCHMARK_MAIN();
