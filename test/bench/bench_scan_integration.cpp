// make bench: one scan integration (both layers, no-return clearing, lazy decay) on an 800 x 800
// grid at 0.05 m, 541 and 1081 beams over 270 deg, a room with door gaps, walking pedestrians and
// a moving sensor. `--dump=PATH` also writes the scans for the numpy reference. `--iterations=N`
// runs exactly N timed scans per beam count, once (for instruction counts under callgrind:
// the difference of two runs with different N is N2 - N1 scans of the steady state).
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <cstring>
#include <string>

#include "bench_scene.hpp"
#include "v2x_perception/core/dynamic_occupancy_grid.hpp"
#include "v2x_perception/core/scan_integrator.hpp"

using namespace v2x_perception;

static void BM_ScanIntegration(benchmark::State& state)
{
  const int n_beams = static_cast<int>(state.range(0));
  const auto scans = bench::makeScans(n_beams, 250);
  DynamicOccupancyGrid grid(bench::benchGeometry(), DynamicGridParams());
  ScanIntegrator integrator{ ScanIntegratorParams() };
  // Warm up: the first pass maps the room, as a running system would have.
  for (const auto& s : scans)
    integrator.integrate(bench::view(s, n_beams), s.pose, grid);
  size_t k = 0;
  double stamp_offset = 10.0;
  for (auto _ : state)
  {
    const bench::Scan& s = scans[k];
    LaserScanView v = bench::view(s, n_beams);
    v.stamp_s += stamp_offset;
    benchmark::DoNotOptimize(integrator.integrate(v, s.pose, grid));
    if (++k == scans.size())
    {
      k = 0;
      stamp_offset += 10.0;
    }
  }
  state.counters["active_dynamic_cells"] = static_cast<double>(grid.activeDynamicCells());
  state.counters["cells_changed_per_scan"] = static_cast<double>(grid.touchedLastUpdate());
}

int main(int argc, char** argv)
{
  int kept = 1;
  long iterations = 0;
  for (int i = 1; i < argc; ++i)
  {
    if (std::strncmp(argv[i], "--dump=", 7) == 0)
      bench::dump(argv[i] + 7, bench::makeScans(541, 250));
    else if (std::strncmp(argv[i], "--iterations=", 13) == 0)
      iterations = std::strtol(argv[i] + 13, nullptr, 10);
    else
      argv[kept++] = argv[i];
  }
  argc = kept;
  auto* b = benchmark::RegisterBenchmark("BM_ScanIntegration", BM_ScanIntegration)
                ->Arg(541)
                ->Arg(1081)
                ->Unit(benchmark::kMicrosecond);
  if (iterations > 0)
    b->Iterations(iterations);
  else
    b->Repetitions(5)->ReportAggregatesOnly(true);
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
