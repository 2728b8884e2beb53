// make bench: one update of the binary-grid conversion on a 4000 x 4000 Gmapping-sized map at
// 0.05 m (Gmapping's default: 200 m x 200 m), with an explored 50 m x 50 m area of rooms (walls,
// free space, noise), and the same spatial kernel applied by brute force (O(cells x kernel area))
// as the reference measured in the same run.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "v2x_perception/core/binary_grid_converter.hpp"
#include "v2x_perception/core/log_odds.hpp"

using namespace v2x_perception;

namespace
{
GridGeometry mapGeometry()
{
  GridGeometry g;
  g.resolution_m = 0.05;
  g.width = g.height = 4000;
  g.origin_x_m = g.origin_y_m = -100.0;
  return g;
}

std::vector<int8_t> explorationMap(const GridGeometry& g, int known_cells)
{
  std::vector<int8_t> map(g.size(), -1);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const int x0 = (g.width - known_cells) / 2, y0 = (g.height - known_cells) / 2;
  for (int y = y0; y < y0 + known_cells; ++y)
    for (int x = x0; x < x0 + known_cells; ++x)
    {
      const bool wall = ((x - x0) % 80 < 2 && (y - y0) % 30 > 6) || ((y - y0) % 80 < 2 && (x - x0) % 30 > 6);
      map[g.linear(x, y)] = wall ? 100 : (u(rng) < 0.01 ? 100 : 0);
    }
  return map;
}
}  // namespace

static void BM_BinaryGridConversion(benchmark::State& state)
{
  const GridGeometry g = mapGeometry();
  const auto map = explorationMap(g, static_cast<int>(state.range(0)));
  BinaryGridConverter conv{ BinaryGridParams() };
  for (auto _ : state)
  {
    conv.update(g, map.data(), map.size());
    benchmark::DoNotOptimize(conv.bands().data());
  }
}
BENCHMARK(BM_BinaryGridConversion)->Arg(1000)->Arg(4000)->Unit(benchmark::kMillisecond)->Repetitions(5)
    ->ReportAggregatesOnly(true);

// Reference: the same max-product Gaussian spread, directly over the 2D kernel footprint.
static void BM_BruteForceKernel(benchmark::State& state)
{
  const GridGeometry g = mapGeometry();
  const auto map = explorationMap(g, static_cast<int>(state.range(0)));
  const BinaryGridParams p;
  const double s = p.spatial_sigma_m / g.resolution_m;
  const int r = static_cast<int>(std::ceil(s * std::sqrt(2.0 * std::log(10.0))));
  std::vector<float> prob(g.size()), out(g.size()), k((2 * r + 1) * (2 * r + 1));
  for (int dy = -r; dy <= r; ++dy)
    for (int dx = -r; dx <= r; ++dx)
      k[(dy + r) * (2 * r + 1) + dx + r] = static_cast<float>(std::exp(-0.5 * (dx * dx + dy * dy) / (s * s)));
  for (size_t i = 0; i < g.size(); ++i)
    prob[i] = map[i] == 100 ? 0.8f : (map[i] == 0 ? 0.05f : 0.0f);
  for (auto _ : state)
  {
    std::fill(out.begin(), out.end(), 0.0f);
    for (int y = r; y < g.height - r; ++y)
      for (int x = r; x < g.width - r; ++x)
      {
        float m = 0.0f;
        for (int dy = -r; dy <= r; ++dy)
          for (int dx = -r; dx <= r; ++dx)
            m = std::max(m, prob[g.linear(x + dx, y + dy)] * k[(dy + r) * (2 * r + 1) + dx + r]);
        out[g.linear(x, y)] = m;
      }
    benchmark::DoNotOptimize(out.data());
  }
}
BENCHMARK(BM_BruteForceKernel)->Arg(1000)->Unit(benchmark::kMillisecond)->Iterations(1)->Repetitions(1);

BENCHMARK_MAIN();
