// make bench: occupancy prediction (issue 6), 31 horizons (0..30 s) on a 400 x 400 window at
// 0.05 m with 10 pedestrian-like objects (discs of radius 4 cells, 0.3-1.2 m/s in all
// directions), static layer combined and quantized. Covariance: isotropic velocity standard
// deviation 0.03 m/s (the figure), or a full track covariance (speed 0.04 m/s along the
// heading, 0.02 m/s across, position 0.03 m, position-velocity correlation 0.3): rotated,
// elongated spreads. Stop-and-go: 2 or all 10 of the objects a two-hypothesis mixture (issue 16;
// stop rate 0.3/s, start rate 0.4/s, half of them standing now). Reference in the same run: 0
// objects (static layer and the 31 copies only).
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
    const Eigen::Vector2d along(std::cos(th), std::sin(th)), across(-along.y(), along.x());
    o.velocity_mps = v * along;
    o.velocity_covariance_m2ps2 = 0.03 * 0.03 * Eigen::Matrix2d::Identity();
    if (state.range(2))
    {
      o.velocity_covariance_m2ps2 = 0.04 * 0.04 * along * along.transpose() + 0.02 * 0.02 * across * across.transpose();
      o.position_covariance_m2 = 0.03 * 0.03 * Eigen::Matrix2d::Identity();
      o.position_velocity_covariance_m2ps = 0.3 * 0.03 * 0.03 * Eigen::Matrix2d::Identity();
    }
    if (&o - objects.data() < state.range(3))
    {
      o.stop_rate_hz = 0.3;
      o.start_rate_hz = 0.4;
      o.walk_velocity_mps = o.velocity_mps;
      o.walking_now = (&o - objects.data()) % 2 == 0;
    }
  }
  std::vector<std::vector<int8_t>> bands;
  for (auto _ : state)
  {
    predictor.predict(ps, objects, bands);
    benchmark::DoNotOptimize(bands.data());
  }
  state.counters["horizons"] = static_cast<double>(bands.size());
}
// args: objects, paper-exact mode, full track covariance, stop-and-go objects
BENCHMARK(BM_Prediction)
    ->Args({ 10, 0, 0, 0 })
    ->Args({ 10, 0, 1, 0 })
    ->Args({ 10, 1, 0, 0 })
    ->Args({ 10, 0, 1, 2 })
    ->Args({ 10, 0, 1, 10 })
    ->Args({ 0, 0, 0, 0 })
    ->Unit(benchmark::kMicrosecond)
    ->Repetitions(5)
    ->ReportAggregatesOnly(true);

BENCHMARK_MAIN();
