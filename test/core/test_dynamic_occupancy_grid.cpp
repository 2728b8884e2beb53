#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "v2x_perception/core/dynamic_occupancy_grid.hpp"
#include "v2x_perception/core/log_odds.hpp"
#include "v2x_perception/core/ray_traversal.hpp"

using namespace v2x_perception;

namespace
{
GridGeometry smallGeometry()
{
  GridGeometry g;
  g.resolution_m = 0.05;
  g.width = 8;
  g.height = 4;
  return g;
}

void hit(DynamicOccupancyGrid& grid, size_t cell, double t)
{
  grid.beginUpdate(t);
  grid.observeHit(cell);
  grid.endUpdate();
}

void freeCell(DynamicOccupancyGrid& grid, size_t cell, double t)
{
  grid.beginUpdate(t);
  grid.observeFree(cell);
  grid.endUpdate();
}
}  // namespace

TEST(DynamicOccupancyGrid, unknownUntilObserved)
{
  DynamicOccupancyGrid grid(smallGeometry(), DynamicGridParams());
  EXPECT_FALSE(grid.observed(0));
  EXPECT_FLOAT_EQ(grid.staticProbability(0), 0.5f);
  EXPECT_EQ(grid.totalBands()[0], -1);
  EXPECT_EQ(grid.binary()[0], -1);
  freeCell(grid, 0, 1.0);
  EXPECT_TRUE(grid.observed(0));
  EXPECT_EQ(grid.totalBands()[1], -1);
}

TEST(DynamicOccupancyGrid, staticLogOddsUpdateAndClamping)
{
  DynamicGridParams p;
  DynamicOccupancyGrid grid(smallGeometry(), p);
  hit(grid, 3, 0.1);
  EXPECT_NEAR(grid.staticProbability(3), p.static_hit_probability, 1e-6);
  hit(grid, 3, 0.2);
  EXPECT_NEAR(grid.staticProbability(3), probability(2.0 * logOdds(p.static_hit_probability)), 1e-6);
  for (int i = 0; i < 50; ++i)
    hit(grid, 3, 0.3 + i * 0.1);
  EXPECT_NEAR(grid.staticProbability(3), p.static_max_probability, 1e-5);
  EXPECT_EQ(grid.staticBands()[3], 100);
  EXPECT_EQ(grid.binary()[3], 100);
  for (int i = 0; i < 100; ++i)
    freeCell(grid, 3, 10.0 + i * 0.1);
  EXPECT_NEAR(grid.staticProbability(3), p.static_min_probability, 1e-5);
  EXPECT_EQ(grid.staticBands()[3], 0);
  EXPECT_EQ(grid.binary()[3], 0);
}

TEST(DynamicOccupancyGrid, setParamsKeepsTheEvidenceAndAppliesToTheNextUpdates)
{
  DynamicGridParams p;
  DynamicOccupancyGrid grid(smallGeometry(), p);
  hit(grid, 3, 0.1);
  DynamicGridParams q = p;
  q.static_hit_probability = 0.9;
  grid.setParams(q);
  EXPECT_NEAR(grid.staticProbability(3), p.static_hit_probability, 1e-6);  // kept
  hit(grid, 3, 0.2);
  EXPECT_NEAR(grid.staticProbability(3), probability(logOdds(p.static_hit_probability) + logOdds(0.9)), 1e-6);
  // Refused as a whole: an invalid combination, or what the exported cells already hold.
  DynamicGridParams bad = q;
  bad.static_free_threshold = 0.5 * bad.static_min_probability;
  EXPECT_THROW(grid.setParams(bad), std::invalid_argument);
  bad = q;
  bad.free_as_unknown = true;
  EXPECT_THROW(grid.setParams(bad), std::invalid_argument);
  EXPECT_DOUBLE_EQ(grid.params().static_free_threshold, q.static_free_threshold);
  EXPECT_DOUBLE_EQ(grid.params().static_hit_probability, 0.9);
}

TEST(DynamicOccupancyGrid, unknownStructureNeverBecomesDynamic)
{
  DynamicOccupancyGrid grid(smallGeometry(), DynamicGridParams());
  for (int i = 0; i < 5; ++i)
    hit(grid, 5, 0.04 * i);
  EXPECT_FLOAT_EQ(grid.dynamicProbability(5), 0.0f);
  EXPECT_EQ(grid.dynamicBands()[5], 0);
  EXPECT_EQ(grid.totalBands()[5], 100);
  EXPECT_EQ(grid.activeDynamicCells(), 0u);
}

TEST(DynamicOccupancyGrid, hitOnFreeCellIsDynamicWithinTwoScans)
{
  DynamicGridParams p;
  DynamicOccupancyGrid grid(smallGeometry(), p);
  double t = 0.0;
  for (int i = 0; i < 10; ++i, t += 0.04)
    freeCell(grid, 7, t);
  const float static_before = grid.staticProbability(7);
  ASSERT_LT(static_before, 0.1f);
  hit(grid, 7, t);
  EXPECT_NEAR(grid.dynamicProbability(7), p.dynamic_hit_probability, 1e-6);
  hit(grid, 7, t + 0.04);
  EXPECT_GE(grid.totalProbability(7), 0.75f);
  EXPECT_EQ(grid.totalBands()[7], 100);
  EXPECT_EQ(grid.dynamicBands()[7], 100);
  // The static layer only learned slowly: it stays in the free band.
  EXPECT_LT(grid.staticProbability(7), 0.1f);
  EXPECT_EQ(grid.staticBands()[7], 0);
  // Total is the probabilistic sum of the layers.
  const float ps = grid.staticProbability(7), pd = grid.dynamicProbability(7);
  EXPECT_NEAR(grid.totalProbability(7), 1.0f - (1.0f - ps) * (1.0f - pd), 1e-6);
}

TEST(DynamicOccupancyGrid, seenFreeReturnsToStaticValue)
{
  DynamicGridParams p;
  DynamicOccupancyGrid grid(smallGeometry(), p);
  double t = 0.0;
  for (int i = 0; i < 10; ++i, t += 0.04)
    freeCell(grid, 2, t);
  for (int i = 0; i < 3; ++i, t += 0.04)
    hit(grid, 2, t);
  ASSERT_EQ(grid.totalBands()[2], 100);
  freeCell(grid, 2, t);
  t += 0.04;
  freeCell(grid, 2, t);
  EXPECT_LT(grid.dynamicProbability(2), 0.1f);
  EXPECT_EQ(grid.totalBands()[2], grid.staticBands()[2]);
  EXPECT_EQ(grid.totalBands()[2], 0);
}

TEST(DynamicOccupancyGrid, unobservedDynamicCellsDecayWithTheTimeConstant)
{
  DynamicGridParams p;
  p.dynamic_decay_time_s = 1.5;
  DynamicOccupancyGrid grid(smallGeometry(), p);
  double t = 0.0;
  for (int i = 0; i < 10; ++i, t += 0.04)
    freeCell(grid, 4, t);
  hit(grid, 4, t);
  const float p0 = grid.dynamicProbability(4);
  // Other cells are observed; cell 4 is not (occluded): lazy decay in endUpdate.
  freeCell(grid, 0, t + 0.75);
  EXPECT_NEAR(grid.dynamicProbability(4), p0 * std::exp(-0.75 / 1.5), 1e-5);
  freeCell(grid, 0, t + 3.0);
  EXPECT_NEAR(grid.dynamicProbability(4), p0 * std::exp(-3.0 / 1.5), 1e-5);
  freeCell(grid, 0, t + 10.0);
  EXPECT_FLOAT_EQ(grid.dynamicProbability(4), 0.0f);
  EXPECT_EQ(grid.activeDynamicCells(), 0u);
  EXPECT_EQ(grid.totalBands()[4], grid.staticBands()[4]);
}

TEST(DynamicOccupancyGrid, standingObjectStaysVisibleAsTheStaticLayerLearns)
{
  DynamicOccupancyGrid grid(smallGeometry(), DynamicGridParams());
  double t = 0.0;
  for (int i = 0; i < 10; ++i, t += 0.04)
    freeCell(grid, 6, t);
  for (int i = 0; i < 2000; ++i, t += 0.04)
  {
    hit(grid, 6, t);
    ASSERT_EQ(grid.totalBands()[6], 100) << "scan " << i;
  }
  EXPECT_GT(grid.staticProbability(6), 0.9f);  // long-term evidence made it static
}

TEST(DynamicOccupancyGrid, hitWinsOverFreeWithinOneUpdate)
{
  DynamicOccupancyGrid grid(smallGeometry(), DynamicGridParams());
  grid.beginUpdate(1.0);
  grid.observeHit(1);
  grid.observeFree(1);
  grid.endUpdate();
  EXPECT_GT(grid.staticProbability(1), 0.5f);
}

TEST(DynamicOccupancyGrid, timeRunningBackwardsDoesNotReviveEvidence)
{
  DynamicOccupancyGrid grid(smallGeometry(), DynamicGridParams());
  double t = 0.0;
  for (int i = 0; i < 10; ++i, t += 0.04)
    freeCell(grid, 4, t);
  hit(grid, 4, t);
  const float p0 = grid.dynamicProbability(4);
  freeCell(grid, 0, t - 5.0);
  EXPECT_LE(grid.dynamicProbability(4), p0);
}

TEST(DynamicOccupancyGrid, freeAsUnknownExportsTable1Literally)
{
  DynamicGridParams p;
  p.free_as_unknown = true;
  DynamicOccupancyGrid grid(smallGeometry(), p);
  for (int i = 0; i < 10; ++i)
    freeCell(grid, 0, 0.04 * i);
  EXPECT_EQ(grid.totalBands()[0], -1);
  EXPECT_EQ(grid.binary()[0], 0);
}

TEST(DynamicOccupancyGrid, shiftOriginKeepsOverlappingEvidence)
{
  DynamicOccupancyGrid grid(smallGeometry(), DynamicGridParams());
  const GridGeometry g = grid.geometry();
  hit(grid, g.linear(5, 2), 0.0);
  grid.shiftOrigin(2, 1);
  EXPECT_NEAR(grid.geometry().origin_x_m, 0.1, 1e-12);
  EXPECT_NEAR(grid.geometry().origin_y_m, 0.05, 1e-12);
  EXPECT_TRUE(grid.observed(g.linear(3, 1)));
  EXPECT_EQ(grid.totalBands()[g.linear(3, 1)], 70);
  EXPECT_FALSE(grid.observed(g.linear(5, 2)));
  EXPECT_EQ(grid.totalBands()[g.linear(7, 3)], -1);
}

TEST(DynamicGridParams, validationNamesTheField)
{
  DynamicGridParams p;
  EXPECT_EQ(p.validate(), "");
  p.static_min_probability = 0.2;
  EXPECT_NE(p.validate().find("static_min_probability"), std::string::npos);
  p = DynamicGridParams();
  p.dynamic_decay_time_s = 0.0;
  EXPECT_NE(p.validate().find("dynamic_decay_time_s"), std::string::npos);
  EXPECT_THROW(DynamicOccupancyGrid(smallGeometry(), p), std::invalid_argument);
  GridGeometry bad;
  EXPECT_THROW(DynamicOccupancyGrid(bad, DynamicGridParams()), std::invalid_argument);
}

TEST(DynamicOccupancyGrid, flickerNextToStaticStructureIsNotMotion)
{
  DynamicOccupancyGrid grid(smallGeometry(), DynamicGridParams());
  const GridGeometry& g = grid.geometry();
  double t = 0.0;
  // Cell (3, 1) is a wall; its neighbour (3, 2) has been seen free many times.
  for (int i = 0; i < 20; ++i, t += 0.04)
  {
    grid.beginUpdate(t);
    grid.observeHit(g.linear(3, 1));
    grid.observeFree(g.linear(3, 2));
    grid.observeFree(g.linear(6, 2));
    grid.endUpdate();
  }
  hit(grid, g.linear(3, 2), t);  // a noisy echo of the wall lands next to it
  EXPECT_FLOAT_EQ(grid.dynamicProbability(g.linear(3, 2)), 0.0f);
  hit(grid, g.linear(6, 2), t + 0.04);  // away from structure: motion
  EXPECT_GT(grid.dynamicProbability(g.linear(6, 2)), 0.5f);
}

TEST(DynamicOccupancyGrid, cellsWithOnlyFreeEvidenceExportAsFree)
{
  DynamicOccupancyGrid grid(smallGeometry(), DynamicGridParams());
  freeCell(grid, 3, 0.0);  // one beam through an unknown cell: P_s 0.4, yet nothing was seen
  EXPECT_NEAR(grid.staticProbability(3), 0.4, 1e-6);
  EXPECT_EQ(grid.staticBands()[3], 0);
  EXPECT_EQ(grid.totalBands()[3], 0);
  EXPECT_EQ(grid.binary()[3], 0);
  hit(grid, 3, 0.04);  // with an echo the bands follow the probability again
  EXPECT_EQ(grid.staticBands()[3], ProbabilityBands().quantize(grid.staticProbability(3)));
}

TEST(DynamicOccupancyGrid, anUpdateLeftWithoutEndUpdateDoesNotBlockTheNext)
{
  DynamicOccupancyGrid grid(smallGeometry(), DynamicGridParams());
  grid.beginUpdate(1.0);
  grid.observeFree(2);
  grid.observeHit(5);
  grid.beginUpdate(2.0);  // the first update never ended: its cells count again
  grid.observeFree(2);
  grid.observeHit(5);
  grid.observeFree(5);  // the hit of this update wins
  grid.endUpdate();
  EXPECT_NEAR(grid.staticProbability(2), probability(2.0 * logOdds(0.4)), 1e-6);
  EXPECT_NEAR(grid.staticProbability(5), probability(2.0 * logOdds(0.7)), 1e-6);
}

TEST(DynamicOccupancyGrid, observeFreeAlongRayEqualsObserveFreePerCell)
{
  // Free cells, static structure and a dynamic cell along one row; with and without stopping at
  // structure, the ray gives what observeFree() per cell of traverseRay() gives.
  for (const bool stop : { false, true })
  {
    DynamicOccupancyGrid a(smallGeometry(), DynamicGridParams()), b(smallGeometry(), DynamicGridParams());
    const GridGeometry& g = a.geometry();
    for (int k = 0; k < 12; ++k)
    {
      for (DynamicOccupancyGrid* grid : { &a, &b })
      {
        grid->beginUpdate(0.04 * k);
        if (k < 10)
          grid->observeHit(g.linear(5, 1));  // structure
        if (k == 11)
          grid->observeHit(g.linear(2, 1));  // on free ground: dynamic
      }
      a.observeFreeAlongRay(0.5, 1.5, 7.5, 1.5, stop);
      traverseRay(0.5, 1.5, 7.5, 1.5, g.width, g.height, [&](int x, int y, bool) {
        if (stop && b.staticOccupied(g.linear(x, y)))
          return false;
        b.observeFree(g.linear(x, y));
        return true;
      });
      a.endUpdate();
      b.endUpdate();
      ASSERT_EQ(a.totalBands(), b.totalBands()) << k;
      for (size_t i = 0; i < g.size(); ++i)
      {
        ASSERT_EQ(a.staticProbability(i), b.staticProbability(i)) << k << " " << i;
        ASSERT_EQ(a.dynamicProbability(i), b.dynamicProbability(i)) << k << " " << i;
      }
    }
    EXPECT_TRUE(a.staticOccupied(g.linear(5, 1)));
    EXPECT_GT(a.dynamicProbability(g.linear(2, 1)), 0.5f);
  }
}

TEST(DynamicOccupancyGrid, echoesOnStructureAreStaticHitsEvenInADynamicCell)
{
  // Cell (3, 2) became dynamic (the end of a kerb seen free through a gap); echoes that the scan
  // integrator finds on a segment of structure are static hits there, and the motion decays.
  DynamicOccupancyGrid grid(smallGeometry(), DynamicGridParams());
  const size_t end = grid.geometry().linear(3, 2);
  double t = 0.0;
  for (int i = 0; i < 10; ++i, t += 0.04)
    freeCell(grid, end, t);
  hit(grid, end, t);
  ASSERT_GT(grid.dynamicProbability(end), 0.5f);
  EXPECT_TRUE(grid.hitIsMotion(end));
  for (int i = 0; i < 50; ++i)  // 2 s
  {
    grid.beginUpdate(t += 0.04);
    grid.observeHit(end, DynamicOccupancyGrid::EchoContext::kOnStructure);
    grid.endUpdate();
  }
  EXPECT_TRUE(grid.staticOccupied(end));
  EXPECT_LT(grid.dynamicBands()[end], 70);
}
