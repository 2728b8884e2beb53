// make bench: occupancy prediction (issue 6), 31 horizons (0..30 s) on a 400 x 400 window at
// 0.05 m with 10 pedestrian-like objects (discs of radius 4 cells, 0.3-1.2 m/s in all
// directions, velocity standard deviation 0.03 m/s), static layer combined and quantized.
// Goal: median under 2 ms.
#include <benchmark/benchmark.h>

#include <cmath>
#include <random>

#include "v2x_perception/core/occupancy_predictor.hpp"

using namespace v2x_perception;

static void BM_Prediction(benchmark::State& state)
{
  const int n_objects = static_cast<int>(state.range(0));
  GridGeometry g;
  g.resolution_m = 0.05;
  g.width = g.height = 400;
  OccupancyPredictorParams params;
  params.mode = state.range(1) ? PredictionMode::kPaperExact : PredictionMode::kTracked;
  OccupancyPredictor predictor(g, params);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> pos(100, 300), heading(-M_PI, M_PI), speed(0.3, 1.2);
  std::vector<float> ps(g.size(), 0.02f);
  for (int x = 0; x < g.width; ++x)  // two walls
    ps[g.linear(x, 20)] = ps[g.linear(x, 380)] = 0.95f;
  std::vector<PredictionObject> objects(n_objects);
  for (PredictionObject& o : objects)
  {
    const int cx = static_cast<int>(pos(rng)), cy = static_cast<int>(pos(rng));
    for (int y = -4; y <= 4; ++y)
      for (int x = -4; x <= 4; ++x)
        if (x * x + y * y <= 16)
          o.cells.push_back({ cx + x, cy + y, 0.9f });
    const double th = heading(rng), v = speed(rng);
    o.velocity_mps = v * Eigen::Vector2d(std::cos(th), std::sin(th));
    o.velocity_covariance_m2ps2 = 0.03 * 0.03 * Eigen::Matrix2d::Identity();
  }
  std::vector<std::vector<int8_t>> bands;
  for (auto _ : state)
  {
    predictor.predict(ps, objects, bands);
    benchmark::DoNotOptimize(bands.data());
  }
  state.counters["horizons"] = static_cast<double>(bands.size());
}
// args: objects, paper-exact mode
BENCHMARK(BM_Prediction)->Args({ 10, 0 })->Args({ 10, 1 })->Args({ 0, 0 })->Unit(benchmark::kMicrosecond)
    ->Repetitions(5)->ReportAggregatesOnly(true);

BENCHMARK_MAIN();
