#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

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
  const std::vector<float> ranges{ kNan, 0.01f, -kInf };
  const ScanStats st = integrator.integrate(scanOf(ranges, 0.0, 0.1, 1.0), Pose2D{ 0.01, 0.01, 0.0 }, grid);
  EXPECT_EQ(st.ignored, 3u);
  EXPECT_FALSE(grid.observed(cellAt(grid, 0.01, 0.01)));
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
  integrator.integrate(scanOf(dropout, 0.0, 0.01, 1.0), Pose2D{ 0.01, 0.01, 0.0 }, grid);
  EXPECT_TRUE(grid.staticOccupied(wall_cell));
  EXPECT_FALSE(grid.observed(cellAt(grid, 2.5, 0.01)));
  EXPECT_LT(grid.staticProbability(cellAt(grid, 1.5, 0.01)), 0.1f);
}
