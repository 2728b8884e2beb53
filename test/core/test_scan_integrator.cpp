#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>
#include <random>
#include <vector>

#include "v2x_perception/core/ray_traversal.hpp"
#include "v2x_perception/core/scan_integrator.hpp"

using namespace v2x_perception;

namespace
{
constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr float kNan = std::numeric_limits<float>::quiet_NaN();

GridGeometry geometry()
{
  GridGeometry g;
  g.resolution_m = 0.05;
  g.width = 200;  // 10 m x 10 m, sensor at the centre
  g.height = 200;
  g.origin_x_m = -5.0;
  g.origin_y_m = -5.0;
  return g;
}

LaserScanView scanOf(const std::vector<float>& ranges, double angle_min, double inc, double stamp)
{
  LaserScanView s;
  s.angle_min = angle_min;
  s.angle_increment = inc;
  s.angle_max = angle_min + inc * (ranges.size() - 1);
  s.range_min = 0.05;
  s.range_max = 20.0;
  s.ranges = ranges.data();
  s.count = ranges.size();
  s.stamp_s = stamp;
  return s;
}

size_t cellAt(const DynamicOccupancyGrid& grid, double x, double y)
{
  const CellIndex c = grid.geometry().cellOf(x, y);
  return grid.geometry().linear(c);
}
}  // namespace

TEST(ScanIntegrator, singleBeamMarksFreeCellsAndTheHit)
{
  DynamicOccupancyGrid grid(geometry(), DynamicGridParams());
  ScanIntegrator integrator{ ScanIntegratorParams() };
  const std::vector<float> ranges{ 1.0f };
  const ScanStats st = integrator.integrate(scanOf(ranges, 0.0, 0.01, 1.0), Pose2D{ 0.01, 0.01, 0.0 }, grid);
  EXPECT_EQ(st.hits, 1u);
  // Echo at x = 1.01: cell [1.00, 1.05) is occupied; cells from the sensor up to it are free.
  EXPECT_GT(grid.staticProbability(cellAt(grid, 1.02, 0.01)), 0.5f);
  for (double x = 0.02; x < 0.99; x += 0.05)
    EXPECT_LT(grid.staticProbability(cellAt(grid, x, 0.01)), 0.5f) << x;
  EXPECT_FALSE(grid.observed(cellAt(grid, 1.07, 0.01)));
  EXPECT_FALSE(grid.observed(cellAt(grid, 0.5, 0.2)));
}

TEST(ScanIntegrator, noReturnBeamsClearUpToTheClearingRange)
{
  ScanIntegratorParams params;
  params.no_return_clear_range_m = 2.0;
  DynamicOccupancyGrid grid(geometry(), DynamicGridParams());
  ScanIntegrator integrator(params);
  const std::vector<float> ranges{ kInf, 25.0f };  // +inf and >= range_max
  const ScanStats st = integrator.integrate(scanOf(ranges, 0.0, M_PI / 2, 1.0), Pose2D{ 0.01, 0.01, 0.0 }, grid);
  EXPECT_EQ(st.no_return, 2u);
  EXPECT_TRUE(grid.observed(cellAt(grid, 1.99, 0.01)));
  EXPECT_LT(grid.staticProbability(cellAt(grid, 1.99, 0.01)), 0.5f);
  EXPECT_FALSE(grid.observed(cellAt(grid, 2.06, 0.01)));
  EXPECT_TRUE(grid.observed(cellAt(grid, 0.01, 1.99)));
}

TEST(ScanIntegrator, disabledClearingLeavesNoReturnBeamsUnused)
{
  ScanIntegratorParams params;
  params.no_return_clear_range_m = 0.0;
  DynamicOccupancyGrid grid(geometry(), DynamicGridParams());
  ScanIntegrator integrator(params);
  const std::vector<float> ranges{ kInf };
  integrator.integrate(scanOf(ranges, 0.0, 0.01, 1.0), Pose2D{ 0.01, 0.01, 0.0 }, grid);
  EXPECT_FALSE(grid.observed(cellAt(grid, 1.0, 0.01)));
}

TEST(ScanIntegrator, nanAndShortBeamsAreIgnored)
{
  DynamicOccupancyGrid grid(geometry(), DynamicGridParams());
  ScanIntegrator integrator{ ScanIntegratorParams() };
  const std::vector<float> ranges{ kNan, 0.01f, -kInf, 0.0f };
  const ScanStats st = integrator.integrate(scanOf(ranges, 0.0, 0.1, 1.0), Pose2D{ 0.01, 0.01, 0.0 }, grid);
  EXPECT_EQ(st.ignored, 3u);    // NaN, below range_min, and 0 (REP 117: no valid reading)
  EXPECT_EQ(st.too_close, 1u);  // -inf: something within range_min
  EXPECT_EQ(st.hits + st.no_return, 0u);
  for (double d = 0.05; d < 3.0; d += 0.05)
    for (int k = 0; k < 4; ++k)
      EXPECT_FALSE(grid.observed(cellAt(grid, 0.01 + d * std::cos(0.1 * k), 0.01 + d * std::sin(0.1 * k))));
}

TEST(ScanIntegrator, driversThatSendZeroForNoEchoClearWithTheParameter)
{
  // A pedestrian's cell, then beams of 0 through it: a SICK/Hokuyo driver's "no echo". With
  // zero_range_is_no_return the beam clears like +inf (the cell is freed); without, 0 is below
  // range_min and nothing changes. range_max + 1 is no return in either case.
  for (const bool zero_clears : { false, true })
  {
    ScanIntegratorParams params;
    params.no_return_clear_range_m = 5.0;
    params.zero_range_is_no_return = zero_clears;
    params.isolated_echoes_static = false;  // a one-beam "pedestrian", judged by its cell
    DynamicOccupancyGrid grid(geometry(), DynamicGridParams());
    ScanIntegrator integrator(params);
    const Pose2D pose{ 0.01, 0.01, 0.0 };
    const std::vector<float> free_first{ 3.0f };  // the ground seen free first, then the pedestrian
    for (int k = 1; k <= 10; ++k)
      integrator.integrate(scanOf(free_first, 0.0, 0.01, 0.1 * k), pose, grid);
    const std::vector<float> pedestrian{ 2.0f };
    integrator.integrate(scanOf(pedestrian, 0.0, 0.01, 1.1), pose, grid);
    const size_t cell = cellAt(grid, 2.02, 0.01);
    ASSERT_GT(grid.dynamicProbability(cell), 0.7f);
    const std::vector<float> zero{ 0.0f };
    const ScanStats st = integrator.integrate(scanOf(zero, 0.0, 0.01, 1.2), pose, grid);
    EXPECT_EQ(st.no_return, zero_clears ? 1u : 0u);
    EXPECT_EQ(st.ignored, zero_clears ? 0u : 1u);
    if (zero_clears)
      EXPECT_LT(grid.dynamicProbability(cell), 0.2f);
    else
      EXPECT_GT(grid.dynamicProbability(cell), 0.7f);
    const std::vector<float> above_max{ 21.0f };  // range_max + 1
    EXPECT_EQ(integrator.integrate(scanOf(above_max, 0.0, 0.01, 1.3), pose, grid).no_return, 1u);
  }
}

TEST(ScanIntegrator, sensorYawRotatesTheBeams)
{
  DynamicOccupancyGrid grid(geometry(), DynamicGridParams());
  ScanIntegrator integrator{ ScanIntegratorParams() };
  const std::vector<float> ranges{ 2.0f };
  integrator.integrate(scanOf(ranges, 0.0, 0.01, 1.0), Pose2D{ 0.01, 0.01, M_PI / 2 }, grid);
  EXPECT_GT(grid.staticProbability(cellAt(grid, 0.01, 2.02)), 0.5f);
}

TEST(ScanIntegrator, walkingObjectOnFreeGroundIsDynamicAndLeavesNoTrail)
{
  DynamicOccupancyGrid grid(geometry(), DynamicGridParams());
  ScanIntegrator integrator{ ScanIntegratorParams() };
  // A fan of 181 beams over 180 deg; a wall at y = 4 m; an object crossing at x in front.
  const int n = 181;
  const double inc = M_PI / (n - 1);
  auto rangesWithObjectAt = [&](double obj_x, bool object) {
    std::vector<float> r(n);
    for (int i = 0; i < n; ++i)
    {
      const double a = i * inc;
      const double s = std::sin(a), c = std::cos(a);
      double range = s > 1e-6 ? 4.0 / s : kInf;
      if (object)
      {
        // circle radius 0.25 at (obj_x, 2)
        const double b = c * obj_x + s * 2.0;
        const double disc = b * b - (obj_x * obj_x + 4.0 - 0.0625);
        if (disc >= 0.0 && b - std::sqrt(disc) > 0.0)
          range = std::min(range, b - std::sqrt(disc));
      }
      r[i] = range > 20.0 ? kInf : static_cast<float>(range);
    }
    return r;
  };
  double t = 0.0;
  for (int k = 0; k < 20; ++k, t += 0.04)
  {
    const auto r = rangesWithObjectAt(0.0, false);
    integrator.integrate(scanOf(r, 0.0, inc, t), Pose2D{ 0.0, 0.0, 0.0 }, grid);
  }
  const size_t wall = cellAt(grid, 0.0, 4.02);
  EXPECT_EQ(grid.totalBands()[wall], 100);
  EXPECT_EQ(grid.dynamicBands()[wall], 0) << "static structure must not be dynamic";
  // The object appears at x = -1 and walks to +1 m at 1 m/s.
  for (int k = 0; k <= 50; ++k, t += 0.04)
  {
    const auto r = rangesWithObjectAt(-1.0 + k * 0.04, true);
    integrator.integrate(scanOf(r, 0.0, inc, t), Pose2D{ 0.0, 0.0, 0.0 }, grid);
    if (k == 1)
    {
      EXPECT_EQ(grid.totalBands()[cellAt(grid, -0.96, 1.76)], 100) << "object within two scans";
    }
  }
  EXPECT_EQ(grid.totalBands()[cellAt(grid, 1.0, 1.76)], 100);
  EXPECT_EQ(grid.dynamicBands()[cellAt(grid, 1.0, 1.76)], 100);
  // Where it started, the ground is free again (no trail), and the wall is unchanged.
  for (double x = -1.0; x < 0.5; x += 0.05)
    EXPECT_EQ(grid.totalBands()[cellAt(grid, x, 1.76)], 0) << "trail at x=" << x;
  EXPECT_EQ(grid.totalBands()[wall], 100);
  EXPECT_EQ(grid.dynamicBands()[wall], 0);
}

TEST(ScanIntegrator, validationRejectsMismatchedScans)
{
  std::vector<float> ranges(541, 1.0f);
  LaserScanView s = scanOf(ranges, -3 * M_PI / 4, M_PI / 360, 0.0);
  EXPECT_EQ(ScanIntegrator::validate(s), "");
  s.count = 500;
  EXPECT_NE(ScanIntegrator::validate(s).find("do not match"), std::string::npos);
  s = scanOf(ranges, 0.0, 0.0, 0.0);
  EXPECT_NE(ScanIntegrator::validate(s), "");
  s = scanOf(ranges, kNan, 0.01, 0.0);
  EXPECT_NE(ScanIntegrator::validate(s), "");
  s = scanOf(ranges, 0.0, 0.01, 0.0);
  s.range_max = 0.01;
  EXPECT_NE(ScanIntegrator::validate(s), "");
}

TEST(ScanIntegrator, noReturnBeamsStopAtStaticStructure)
{
  DynamicOccupancyGrid grid(geometry(), DynamicGridParams());
  ScanIntegrator integrator{ ScanIntegratorParams() };
  const std::vector<float> wall{ 2.0f };
  for (int k = 0; k < 10; ++k)
    integrator.integrate(scanOf(wall, 0.0, 0.01, 0.04 * k), Pose2D{ 0.01, 0.01, 0.0 }, grid);
  const size_t wall_cell = cellAt(grid, 2.02, 0.01);
  ASSERT_TRUE(grid.staticOccupied(wall_cell));
  // A dropout (no echo) along the same beam: free space up to the wall, the wall and what lies
  // behind it untouched.
  const std::vector<float> dropout{ kInf };
  integrator.integrate(scanOf(dropout, 0.0, 0.01, 0.5), Pose2D{ 0.01, 0.01, 0.0 }, grid);
  EXPECT_TRUE(grid.staticOccupied(wall_cell));
  EXPECT_FALSE(grid.observed(cellAt(grid, 2.5, 0.01)));
  EXPECT_LT(grid.staticProbability(cellAt(grid, 1.5, 0.01)), 0.1f);
}

TEST(ScanIntegrator, theGhostOfAnObjectThatStoodAtStartUpClearsInOpenSpace)
{
  // Issue 17: a pedestrian stands 2 m in front of the sensor from start-up (its cells become
  // static structure, never seen free), then walks away; behind it is open space (no echo). Its
  // cells leave band >= 70 within 1 s of its going (dropout_hold_s 0.5 s, then the misses); with
  // the old rule (0: every no-return beam stops at structure) they stay for ever.
  const int n = 61;
  const double inc = 0.3 / (n - 1);  // 0.3 rad fan about +x: the pedestrian covers all of it
  for (const double hold : { 0.5, 0.0 })
  {
    DynamicGridParams gp;
    gp.dropout_hold_s = hold;
    DynamicOccupancyGrid grid(geometry(), gp);
    ScanIntegrator integrator{ ScanIntegratorParams() };
    const Pose2D pose{ 0.01, 0.01, 0.0 };
    std::vector<float> standing(n), gone(n, kInf);
    for (int i = 0; i < n; ++i)
      standing[i] = static_cast<float>(2.0 / std::cos(-0.15 + i * inc));  // the plane x = 2 m
    double t = 0.0;
    for (; t < 10.0; t += 0.04)
      integrator.integrate(scanOf(standing, -0.15, inc, t), pose, grid);
    std::vector<size_t> ghost;
    for (size_t c = 0; c < grid.geometry().size(); ++c)
      if (grid.totalBands()[c] >= 70)
        ghost.push_back(c);
    ASSERT_GT(ghost.size(), 10u);
    const double left = t;
    double cleared_after = -1.0;
    for (; t < left + 3.0; t += 0.04)
    {
      integrator.integrate(scanOf(gone, -0.15, inc, t), pose, grid);
      const size_t high = static_cast<size_t>(
          std::count_if(ghost.begin(), ghost.end(), [&](size_t c) { return grid.totalBands()[c] >= 70; }));
      if (high == 0 && cleared_after < 0.0)
        cleared_after = t - left;
    }
    std::printf("dropout_hold_s %.1f: %zu ghost cells at band >= 70, all below after %.2f s (-1: never)\n", hold,
                ghost.size(), cleared_after);
    if (hold > 0.0)
    {
      EXPECT_GE(cleared_after, 0.0) << "the ghost stayed";
      EXPECT_LE(cleared_after, 1.0);
    }
    else
      EXPECT_LT(cleared_after, 0.0) << "the old rule cleared it after " << cleared_after << " s";
  }
}

TEST(ScanIntegrator, aWallSeenThroughDropoutsStays)
{
  // A wall 3 m away, 50 % of the beams without echo (seeded), the sensor standing for 10 s, then
  // driving along it at 1 m/s: at least 99 % of the wall cells stay at band >= 70 throughout.
  std::mt19937 rng(17);
  std::bernoulli_distribution dropout(0.5);
  DynamicOccupancyGrid grid(geometry(), DynamicGridParams());
  ScanIntegrator integrator{ ScanIntegratorParams() };
  const int n = 271;
  const double inc = M_PI / (n - 1);  // a half circle towards +y, the wall at y = 3 m
  std::vector<float> r(n);
  std::vector<size_t> wall;
  size_t worst_kept = std::numeric_limits<size_t>::max(), wall_size = 0;
  for (double t = 0.0; t < 14.0; t += 0.04)
  {
    const double x = t < 10.0 ? -2.0 : -2.0 + (t - 10.0);
    for (int i = 0; i < n; ++i)
    {
      const double a = i * inc, s = std::sin(a);
      const double range = s > 0.2 ? 3.0 / s : 100.0;
      r[i] = range < 20.0 && !dropout(rng) ? static_cast<float>(range) : kInf;
    }
    integrator.integrate(scanOf(r, 0.0, inc, t), Pose2D{ x, 0.01, 0.0 }, grid);
    if (t >= 2.0 && wall.empty())
      for (int cx = 0; cx < grid.geometry().width; ++cx)
      {
        const size_t c = cellAt(grid, grid.geometry().centreX(cx), 3.0);
        if (grid.totalBands()[c] >= 70)
          wall.push_back(c);
      }
    if (!wall.empty())
    {
      wall_size = wall.size();
      worst_kept = std::min(worst_kept, static_cast<size_t>(std::count_if(
                                            wall.begin(), wall.end(), [&](size_t c) { return grid.totalBands()[c] >= 70; })));
    }
  }
  ASSERT_GT(wall_size, 50u);
  std::printf("wall with 50 %% dropouts: at least %zu of %zu cells at band >= 70 throughout\n", worst_kept, wall_size);
  EXPECT_GE(worst_kept, static_cast<size_t>(0.99 * wall_size)) << worst_kept << " of " << wall_size;
}

namespace
{
// A pedestrian (disc of 0.25 m) stands 2 m in front of the sensor from start-up for 2 s (the
// static layer takes it), then walks along +x at speed_mps for walk_s; a wall at 4 m. Returns,
// per scan while it walks, the fraction of its echo cells that are dynamic (>= 70).
std::vector<double> walkOutOfTheStaticLayer(bool structure_by_segment, double speed_mps, double walk_s)
{
  ScanIntegratorParams params;
  params.structure_by_segment = structure_by_segment;
  DynamicOccupancyGrid grid(geometry(), DynamicGridParams());
  ScanIntegrator integrator(params);
  const int n = 541;
  const double inc = M_PI / (n - 1);
  std::vector<float> r(n);
  std::vector<double> fractions;
  for (int k = 0; 0.04 * k < 2.0 + walk_s; ++k)
  {
    const double t = 0.04 * k, ox = -0.5 + speed_mps * std::max(0.0, t - 2.0), oy = 2.0;
    std::vector<size_t> cells;
    for (int i = 0; i < n; ++i)
    {
      const double a = i * inc, c = std::cos(a), s = std::sin(a);
      double range = s > 1e-6 ? 4.0 / s : kInf;
      const double b = c * ox + s * oy, disc = b * b - (ox * ox + oy * oy - 0.0625);
      const bool on_object = disc >= 0.0 && b - std::sqrt(disc) > 0.0 && b - std::sqrt(disc) < range;
      if (on_object)
        range = b - std::sqrt(disc);
      r[i] = range > 20.0 ? kInf : static_cast<float>(range);
      if (on_object)
        cells.push_back(cellAt(grid, range * c, range * s));
    }
    integrator.integrate(scanOf(r, 0.0, inc, t), Pose2D{ 0.0, 0.0, 0.0 }, grid);
    if (t >= 2.0)
      fractions.push_back(static_cast<double>(std::count_if(cells.begin(), cells.end(), [&](size_t c) {
                            return grid.dynamicBands()[c] >= 70;
                          })) / std::max<size_t>(1, cells.size()));
  }
  return fractions;
}
}  // namespace

TEST(ScanIntegrator, aPedestrianWalkingOutOfTheStaticLayerIsDynamicAsAWhole)
{
  // Judged cell by cell only its echoes in cells it has not stood in are motion (the front of
  // its arc); judged with its segment, all of them once most are. At 0.5 m/s for 4 s. (At
  // 0.1-0.2 m/s neither makes it dynamic within 10 s here: every new echo lies next to the cells
  // it stood in, which the neighbourhood test takes for structure.)
  const std::vector<double> by_cell = walkOutOfTheStaticLayer(false, 0.5, 4.0);
  const std::vector<double> by_segment = walkOutOfTheStaticLayer(true, 0.5, 4.0);
  auto mean = [](const std::vector<double>& v) { return std::accumulate(v.begin(), v.end(), 0.0) / v.size(); };
  auto firstWhole = [](const std::vector<double>& v) {
    return static_cast<int>(std::find_if(v.begin(), v.end(), [](double f) { return f >= 0.99; }) - v.begin());
  };
  std::printf("pedestrian walking out of the static layer at 0.5 m/s: its echo cells dynamic, mean over 4 s "
              "%.2f (cell by cell) / %.2f (by segment); all of them after %.2f s / %.2f s\n",
              mean(by_cell), mean(by_segment), 0.04 * firstWhole(by_cell), 0.04 * firstWhole(by_segment));
  EXPECT_GT(mean(by_segment), mean(by_cell));
  EXPECT_LT(firstWhole(by_segment), firstWhole(by_cell));
  EXPECT_GE(by_segment.back(), 0.99);
}

TEST(ScanIntegrator, aDynamicCellBetweenTwoBeamsThatPassItIsCleared)
{
  // Cell C (centre 3.025, 0.025 m) is made dynamic by a single beam; then two beams at -1 and +1
  // deg pass it on either side (5 cm off at 3 m) to echoes at 5 m without crossing it.
  const double through_c = std::atan2(0.025, 3.025), one_deg = M_PI / 180.0;
  for (const bool clear_between : { true, false })
  {
    ScanIntegratorParams params;
    params.clear_between_beams = clear_between;
    params.isolated_echoes_static = false;  // a one-beam object, judged by its cell
    DynamicOccupancyGrid grid(geometry(), DynamicGridParams());
    ScanIntegrator integrator(params);
    const size_t c = cellAt(grid, 3.025, 0.025);
    double t = 0.0;
    for (int k = 0; k < 10; ++k, t += 0.04)
      integrator.integrate(scanOf({ 5.0f }, through_c, 0.01, t), Pose2D{ 0.0, 0.0, 0.0 }, grid);
    integrator.integrate(scanOf({ 3.025f }, through_c, 0.01, t), Pose2D{ 0.0, 0.0, 0.0 }, grid);
    ASSERT_EQ(grid.dynamicBands()[c], 100);
    integrator.integrate(scanOf({ 5.0f, 5.0f }, -one_deg, 2.0 * one_deg, t + 0.04), Pose2D{ 0.0, 0.0, 0.0 }, grid);
    if (clear_between)
      EXPECT_LT(grid.dynamicBands()[c], 70);
    else
      EXPECT_EQ(grid.dynamicBands()[c], 100);
    // Echoes in front of it (an object between the beams' ends and C) clear nothing.
    integrator.integrate(scanOf({ 3.025f }, through_c, 0.01, t + 0.08), Pose2D{ 0.0, 0.0, 0.0 }, grid);
    integrator.integrate(scanOf({ 2.0f, 2.0f }, -one_deg, 2.0 * one_deg, t + 0.12), Pose2D{ 0.0, 0.0, 0.0 }, grid);
    EXPECT_GE(grid.dynamicBands()[c], 70) << clear_between;
  }
}

namespace
{
struct KerbRun
{
  size_t kerb_dynamic = 0;    // cell-scans of band >= 70 dynamic within 0.1 m of the kerb
  size_t walker_scans = 0;    // scans with the walker in view
  size_t walker_detected = 0;  // ... with a band >= 70 dynamic cell within its radius + 0.1 m
};

// Issue 17, false motion while driving: a kerb along y = -2 m (a cell boundary) from x = 0.5 m
// on, lowered before it (a crossing), a house front at y = -4 m and one at +4 m. The sensor drives
// at speed_mps along y = 0 and turns towards the kerb at turn_rate (rad/s); range noise 12 mm
// (seeded). Beams through the crossing see the cells just behind the kerb's end free, the kerb's
// echoes fall on both sides of the boundary. A pedestrian steps out at x = 4.5 m, y = -1 m after
// 0.4 s and walks towards the sensor at 1.2 m/s.
KerbRun driveAlongAKerb(bool structure_by_segment, double speed_mps, double turn_rate, double duration_s,
                        double kerb_y = -2.0, double walker_y = -1.0)
{
  std::mt19937 rng(11);
  std::normal_distribution<double> noise(0.0, 0.012);
  ScanIntegratorParams params;
  params.structure_by_segment = structure_by_segment;
  DynamicOccupancyGrid grid(geometry(), DynamicGridParams());
  ScanIntegrator integrator(params);
  const int n = 541;
  const double inc = 1.5 * M_PI / (n - 1);
  std::vector<float> ranges(n);
  KerbRun run;
  for (int k = 0; 0.04 * k < duration_s; ++k)
  {
    const double t = 0.04 * k;
    const Pose2D pose{ -4.5 + speed_mps * t, 0.0, -turn_rate * t };
    const bool walker = k >= 10;
    const double wx = 4.5 - 1.2 * std::max(0.0, t - 0.4), wy = walker ? walker_y : 100.0;
    for (int i = 0; i < n; ++i)
    {
      const double a = pose.yaw - 0.75 * M_PI + i * inc, dx = std::cos(a), dy = std::sin(a);
      double r = kInf;
      if (dy < -1e-9)
      {
        const double tk = (kerb_y - pose.y) / dy, xk = pose.x + tk * dx;
        r = xk >= 0.5 ? tk : (-4.0 - pose.y) / dy;
      }
      else if (dy > 1e-9)
        r = (4.0 - pose.y) / dy;
      const double px = wx - pose.x, py = wy - pose.y, b = px * dx + py * dy;
      const double disc = b * b - (px * px + py * py - 0.0625);
      if (disc >= 0.0 && b - std::sqrt(disc) > 0.0)
        r = std::min(r, b - std::sqrt(disc));
      ranges[i] = r < 20.0 ? static_cast<float>(r + noise(rng)) : kInf;
    }
    integrator.integrate(scanOf(ranges, -0.75 * M_PI, inc, 1.0 + t), pose, grid);
    const GridGeometry& g = grid.geometry();
    for (int cx = 0; cx < g.width; ++cx)
      for (int cy = 0; cy < g.height; ++cy)
      {
        const double x = g.centreX(cx), y = g.centreY(cy);
        const size_t c = g.linear(cx, cy);
        if (grid.dynamicBands()[c] < 70)
          continue;
        if (x >= 0.45 && std::abs(y - kerb_y) <= 0.1)
          ++run.kerb_dynamic;
      }
    if (walker && k >= 12 && wx > pose.x + 0.5)
    {
      ++run.walker_scans;
      bool seen = false;
      for (double x = wx - 0.35; x <= wx + 0.35 && !seen; x += 0.05)
        for (double y = wy - 0.35; y <= wy + 0.35 && !seen; y += 0.05)
          seen = std::hypot(x - wx, y - wy) <= 0.35 && grid.dynamicBands()[cellAt(grid, x, y)] >= 70;
      run.walker_detected += seen;
    }
  }
  return run;
}
}  // namespace

TEST(ScanIntegrator, aKerbSeenWhileDrivingStaysOutOfTheDynamicLayer)
{
  // 3 m/s for 3 s (the echo noise is seeded: the same figures every run): turning at 0.1 rad/s
  // with the kerb 2 m to the side and the walker in front of it; straight on with the kerb 0.5 m
  // to the side (seen at 6-20 deg) and the walker on the other side.
  struct Case
  {
    double turn_rate, kerb_y, walker_y;
  };
  for (const Case& k : { Case{ 0.1, -2.0, -1.0 }, Case{ 0.0, -0.5, 1.0 } })
  {
    const KerbRun before = driveAlongAKerb(false, 3.0, k.turn_rate, 3.0, k.kerb_y, k.walker_y);
    const KerbRun now = driveAlongAKerb(true, 3.0, k.turn_rate, 3.0, k.kerb_y, k.walker_y);
    std::printf("kerb on a cell boundary %.1f m to the side, 3 m/s, turning at %.1f rad/s: dynamic kerb cell-scans "
                "%zu (cell by cell), %zu (by segment); walker detected in %zu / %zu and %zu / %zu scans\n",
                -k.kerb_y, k.turn_rate, before.kerb_dynamic, now.kerb_dynamic, before.walker_detected,
                before.walker_scans, now.walker_detected, now.walker_scans);
    EXPECT_GT(before.kerb_dynamic, 0u) << "the scene no longer shows the failure it is for";
    EXPECT_EQ(now.kerb_dynamic, 0u);
    ASSERT_GT(now.walker_scans, 40u);
    EXPECT_GE(now.walker_detected, before.walker_detected);
    EXPECT_GE(now.walker_detected, static_cast<size_t>(0.99 * now.walker_scans));
  }
}

namespace
{
// Issue 17, false motion while driving, the case the segments leave: the start of a kerb seen from
// 12-18 m at 5-8 deg. As in the simulator's moving_ego scene: the sensor drives at 1.5 m/s along
// y = 0; a kerb at y = -1.75 m (a cell boundary) up to x = 7 m, lowered to x = 10 m (a crossing),
// then on to x = 40 m; beams through the crossing and beyond the kerb's 20 m of range have no
// echo. At this range the kerb's echoes lie 1-1.5 m apart with no-return beams between them, each
// alone in its segment, and the cells they fall in were seen free through the crossing. A walker on
// the other side (y = +1.5 m) comes towards the sensor at 1 m/s. Range noise 10 mm, seeded.
KerbRun driveTowardsAKerbStart(bool isolated_echoes_static)
{
  std::mt19937 rng(17);
  std::normal_distribution<double> noise(0.0, 0.01);
  ScanIntegratorParams params;
  params.isolated_echoes_static = isolated_echoes_static;
  GridGeometry g;
  g.resolution_m = 0.05;
  g.width = 800;  // x -10 .. 30 m, y -5 .. 5 m
  g.height = 200;
  g.origin_x_m = -10.0;
  g.origin_y_m = -5.0;
  DynamicOccupancyGrid grid(g, DynamicGridParams());
  ScanIntegrator integrator(params);
  const int n = 541;
  const double inc = 1.5 * M_PI / (n - 1), kerb_y = -1.75, walker_y = 1.5;
  std::vector<float> ranges(n);
  KerbRun run;
  for (int k = 0; 0.04 * k < 8.0; ++k)
  {
    const double t = 0.04 * k;
    const Pose2D pose{ -8.0 + 1.5 * t, 0.0, 0.0 };
    const double wx = 14.0 - 1.0 * t;
    for (int i = 0; i < n; ++i)
    {
      const double a = -0.75 * M_PI + i * inc, dx = std::cos(a), dy = std::sin(a);
      double r = kInf;
      if (dy < -1e-9)
      {
        const double tk = kerb_y / dy, xk = pose.x + tk * dx;
        if (xk <= 7.0 || xk >= 10.0)
          r = tk;
      }
      const double px = wx - pose.x, py = walker_y, b = px * dx + py * dy;
      const double disc = b * b - (px * px + py * py - 0.0625);
      if (disc >= 0.0 && b - std::sqrt(disc) > 0.0)
        r = std::min(r, b - std::sqrt(disc));
      ranges[i] = r < 20.0 ? static_cast<float>(r + noise(rng)) : kInf;
    }
    integrator.integrate(scanOf(ranges, -0.75 * M_PI, inc, 1.0 + t), pose, grid);
    for (int cx = 0; cx < g.width; ++cx)
      for (int cy = 0; cy < g.height; ++cy)
      {
        const size_t c = g.linear(cx, cy);
        if (grid.dynamicBands()[c] >= 70 && g.centreX(cx) >= 9.95 && std::abs(g.centreY(cy) - kerb_y) <= 0.1)
          ++run.kerb_dynamic;
      }
    if (wx > pose.x + 0.5 && wx - pose.x < 19.0 && k >= 2)
    {
      ++run.walker_scans;
      bool seen = false;
      for (double x = wx - 0.35; x <= wx + 0.35 && !seen; x += 0.05)
        for (double y = walker_y - 0.35; y <= walker_y + 0.35 && !seen; y += 0.05)
          seen = std::hypot(x - wx, y - walker_y) <= 0.35 && grid.dynamicBands()[cellAt(grid, x, y)] >= 70;
      run.walker_detected += seen;
    }
  }
  return run;
}
}  // namespace

TEST(ScanIntegrator, theStartOfAKerbSeenFromAfarStaysOutOfTheDynamicLayer)
{
  const KerbRun before = driveTowardsAKerbStart(false);
  const KerbRun now = driveTowardsAKerbStart(true);
  std::printf("kerb start seen from 12-18 m while driving at 1.5 m/s: dynamic kerb cell-scans %zu (isolated echoes "
              "judged by their cell), %zu (static unless dynamic); walker detected in %zu / %zu and %zu / %zu scans\n",
              before.kerb_dynamic, now.kerb_dynamic, before.walker_detected, before.walker_scans, now.walker_detected,
              now.walker_scans);
  EXPECT_GT(before.kerb_dynamic, 0u) << "the scene no longer shows the failure it is for";
  EXPECT_EQ(now.kerb_dynamic, 0u);
  ASSERT_GT(now.walker_scans, 100u);
  EXPECT_GE(now.walker_detected, before.walker_detected);
  EXPECT_GE(now.walker_detected, static_cast<size_t>(0.99 * now.walker_scans));
}

namespace
{
// The integration as it was written before the fast path: traverseRay() and one observeFree() per
// cell. ScanIntegrator must give bit-identical grids.
void referenceIntegrate(const LaserScanView& scan, const Pose2D& pose, DynamicOccupancyGrid& grid,
                        const ScanIntegratorParams& params)
{
  const GridGeometry& g = grid.geometry();
  const double inv_res = 1.0 / g.resolution_m;
  const double sx = g.toGridX(pose.x), sy = g.toGridY(pose.y);
  const double hit_limit =
      params.max_hit_range_m > 0.0 ? std::min(params.max_hit_range_m, scan.range_max) : scan.range_max;
  const double clear_range = std::min(params.no_return_clear_range_m, scan.range_max);
  grid.beginUpdate(scan.stamp_s);
  struct Beam
  {
    double end_x, end_y;
    bool no_return;
  };
  std::vector<Beam> beams;
  const double a0 = pose.yaw + scan.angle_min;
  double c = std::cos(a0), s = std::sin(a0);
  const double dc = std::cos(scan.angle_increment), ds = std::sin(scan.angle_increment);
  for (size_t i = 0; i < scan.count; ++i)
  {
    const double r = scan.ranges[i];
    if (i > 0)
    {
      const double c2 = c * dc - s * ds;
      s = s * dc + c * ds;
      c = c2;
    }
    if (std::isnan(r) || r < scan.range_min)
      continue;
    if (r < hit_limit)
    {
      const double ex = sx + r * c * inv_res, ey = sy + r * s * inv_res;
      const int cx = static_cast<int>(std::floor(ex)), cy = static_cast<int>(std::floor(ey));
      if (g.contains({ cx, cy }))
        grid.observeHit(g.linear(cx, cy));
      beams.push_back({ ex, ey, false });
    }
    else if (clear_range > 0.0)
    {
      beams.push_back({ sx + clear_range * c * inv_res, sy + clear_range * s * inv_res, true });
    }
  }
  const int w = g.width, h = g.height;
  for (const Beam& b : beams)
    traverseRay(sx, sy, b.end_x, b.end_y, w, h, [&grid, &b, w](int cx, int cy, bool) {
      const size_t cell = static_cast<size_t>(cy) * w + cx;
      if (b.no_return && grid.stopsNoReturnBeam(cell))
        return false;
      grid.observeFree(cell);
      return true;
    });
  grid.endUpdate();
}

::testing::AssertionResult sameGrids(const DynamicOccupancyGrid& a, const DynamicOccupancyGrid& b)
{
  if (a.totalBands() != b.totalBands() || a.staticBands() != b.staticBands() ||
      a.dynamicBands() != b.dynamicBands() || a.binary() != b.binary())
    return ::testing::AssertionFailure() << "exports differ";
  for (size_t i = 0; i < a.geometry().size(); ++i)
    if (a.observed(i) != b.observed(i) || a.staticOccupied(i) != b.staticOccupied(i) ||
        a.staticProbability(i) != b.staticProbability(i) || a.dynamicProbability(i) != b.dynamicProbability(i))
      return ::testing::AssertionFailure() << "cell " << i << " differs";
  if (a.activeDynamicCells() != b.activeDynamicCells() || a.touchedLastUpdate() != b.touchedLastUpdate())
    return ::testing::AssertionFailure() << "active / touched cells differ";
  return ::testing::AssertionSuccess();
}
}  // namespace

TEST(ScanIntegrator, fastPathGivesTheReferenceGridBitForBit)
{
  // A 6 m x 4 m room with a door gap, two walking objects, a moving and turning sensor (at times
  // outside the grid), range noise, dropouts, NaN and too-short beams, clearing range 6 m.
  std::mt19937 rng(2024);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  ScanIntegratorParams params;
  params.no_return_clear_range_m = 6.0;
  params.structure_by_segment = false;  // the traversal is compared here; these rules have their own tests
  params.isolated_echoes_static = false;
  params.clear_between_beams = false;
  DynamicOccupancyGrid fast(geometry(), DynamicGridParams()), ref(geometry(), DynamicGridParams());
  ScanIntegrator integrator(params);
  const int n = 361;
  const double inc = 1.5 * M_PI / (n - 1);
  std::vector<float> ranges(n);
  for (int k = 0; k < 300; ++k)
  {
    const double t = 0.04 * k;
    Pose2D pose{ -1.5 + 0.2 * t + 0.01 * u(rng), 0.3 * std::sin(t) + 0.01 * u(rng), 0.5 * t };
    if (k % 50 == 49)
      pose = Pose2D{ -5.5 - u(rng), -1.0 + 2.0 * u(rng), u(rng) * 0.5 };  // outside the grid
    const double ox[2] = { -1.0 + std::fmod(0.8 * t, 3.0), 1.5 }, oy[2] = { 0.5, -1.5 + std::fmod(0.6 * t, 3.0) };
    for (int i = 0; i < n; ++i)
    {
      const double a = pose.yaw - 0.75 * M_PI + i * inc, dx = std::cos(a), dy = std::sin(a);
      double r = kInf;
      // walls x = +-3 (door gap y in [-0.5, 0.5] at x = +3), y = +-2
      if (dx > 1e-9 && std::abs(pose.y + (3.0 - pose.x) / dx * dy) > 0.5)
        r = std::min(r, (3.0 - pose.x) / dx);
      if (dx < -1e-9)
        r = std::min(r, (-3.0 - pose.x) / dx);
      if (dy > 1e-9)
        r = std::min(r, (2.0 - pose.y) / dy);
      if (dy < -1e-9)
        r = std::min(r, (-2.0 - pose.y) / dy);
      for (int o = 0; o < 2; ++o)
      {
        const double px = ox[o] - pose.x, py = oy[o] - pose.y, b = px * dx + py * dy;
        const double disc = b * b - (px * px + py * py - 0.04);
        if (disc >= 0.0 && b - std::sqrt(disc) > 0.0)
          r = std::min(r, b - std::sqrt(disc));
      }
      if (r < 0.0)
        r = kInf;
      const double p = u(rng);
      ranges[i] = p < 0.02 ? kInf : p < 0.03 ? kNan : p < 0.04 ? 0.01f : static_cast<float>(r + 0.01 * (u(rng) - 0.5));
    }
    const LaserScanView scan = scanOf(ranges, -0.75 * M_PI, inc, 1.0 + t);
    integrator.integrate(scan, pose, fast);
    referenceIntegrate(scan, pose, ref, params);
    ASSERT_TRUE(sameGrids(fast, ref)) << "scan " << k;
  }
  // The scene exercised what it should: structure, motion, no-return beams stopped at walls.
  size_t structure = 0;
  for (size_t i = 0; i < fast.geometry().size(); ++i)
    structure += fast.staticOccupied(i);
  EXPECT_GT(structure, 100u);
  EXPECT_GT(fast.activeDynamicCells(), 0u);
}

TEST(ScanIntegrator, endPointsNoIntHoldsAreIgnoredNotCast)
{
  // A driver announcing range_max 3e38 with an echo at 1e37 m, and a pose far off the grid: no
  // cell can be computed (the cast to int would be undefined); the beams are ignored, counted.
  DynamicOccupancyGrid grid(geometry(), DynamicGridParams());
  ScanIntegrator integrator{ ScanIntegratorParams() };
  const std::vector<float> ranges{ 1e37f, 1.0f };
  LaserScanView scan = scanOf(ranges, 0.0, 0.1, 1.0);
  scan.range_max = 3e38f;
  ScanStats st = integrator.integrate(scan, Pose2D{ 0.01, 0.01, 0.0 }, grid);
  EXPECT_EQ(st.ignored, 1u);
  EXPECT_EQ(st.hits, 1u);
  st = integrator.integrate(scanOf(ranges, 0.0, 0.1, 2.0), Pose2D{ 1e12, -1e12, 0.0 }, grid);
  EXPECT_EQ(st.ignored, 2u);
  EXPECT_EQ(st.hits, 0u);
}
