// DynamicOccupancyGrid::seedStatic: a prior static map (StaticMappingNodelet's static_map) as the
// static layer.

#include <gtest/gtest.h>

#include <vector>

#include "v2x_perception/core/dynamic_occupancy_grid.hpp"

using namespace v2x_perception;

namespace
{
GridGeometry grid()
{
  GridGeometry g;
  g.resolution_m = 0.05;
  g.width = g.height = 40;  // 2 m x 2 m at the origin
  return g;
}

/*! A 0.1 m map from (-0.5, -0.5): a wall at x in [1.0, 1.1), free elsewhere in y < 1, unknown above. */
GridGeometry mapGeometry()
{
  GridGeometry m;
  m.resolution_m = 0.1;
  m.width = m.height = 30;
  m.origin_x_m = m.origin_y_m = -0.5;
  return m;
}

std::vector<int8_t> mapCells(const GridGeometry& m)
{
  std::vector<int8_t> cells(m.size(), -1);
  for (int y = 0; y < m.height; ++y)
    for (int x = 0; x < m.width; ++x)
    {
      const double wx = m.centreX(x), wy = m.centreY(y);
      if (wy < 1.0)
        cells[m.linear(x, y)] = (wx >= 1.0 && wx < 1.1) ? 100 : 0;
    }
  return cells;
}

size_t cellAt(const GridGeometry& g, double x, double y) { return g.linear(g.cellOf(x, y)); }
}  // namespace

TEST(DynamicGridStaticPrior, SeedsStructureAndFreeSpaceByWorldPosition)
{
  DynamicOccupancyGrid g(grid(), DynamicGridParams());
  const GridGeometry m = mapGeometry();
  const auto cells = mapCells(m);
  const size_t seeded = g.seedStatic(m, cells.data());
  EXPECT_EQ(seeded, 40u * 20u) << "every grid cell below y = 1 m";
  EXPECT_EQ(g.staticBands()[cellAt(grid(), 1.02, 0.5)], 100);
  EXPECT_EQ(g.staticBands()[cellAt(grid(), 1.07, 0.5)], 100) << "0.1 m map cells cover two grid cells";
  EXPECT_EQ(g.totalBands()[cellAt(grid(), 1.02, 0.5)], 100);
  EXPECT_EQ(g.binary()[cellAt(grid(), 1.02, 0.5)], 100);
  EXPECT_EQ(g.totalBands()[cellAt(grid(), 0.5, 0.5)], 0);
  EXPECT_EQ(g.binary()[cellAt(grid(), 0.5, 0.5)], 0);
  EXPECT_EQ(g.totalBands()[cellAt(grid(), 0.5, 1.5)], -1) << "unknown in the map stays unknown";
  EXPECT_FALSE(g.observed(cellAt(grid(), 0.5, 1.5)));
}

TEST(DynamicGridStaticPrior, MotionOnSeededFreeSpaceIsDynamicAtOnce)
{
  DynamicOccupancyGrid g(grid(), DynamicGridParams());
  const GridGeometry m = mapGeometry();
  const auto cells = mapCells(m);
  g.seedStatic(m, cells.data());
  const size_t person = cellAt(grid(), 0.5, 0.5);
  g.beginUpdate(1.0);
  g.observeHit(person);
  g.endUpdate();
  EXPECT_GT(g.dynamicBands()[person], 0) << "seen free before (the prior): a hit there is motion";
  EXPECT_EQ(g.staticBands()[person], 0);
  // Without the prior the same first hit is only slow static evidence, never dynamic.
  DynamicOccupancyGrid blank(grid(), DynamicGridParams());
  blank.beginUpdate(1.0);
  blank.observeHit(person);
  blank.endUpdate();
  EXPECT_EQ(blank.dynamicBands()[person], 0);
}

TEST(DynamicGridStaticPrior, LiveEvidenceWins)
{
  DynamicOccupancyGrid g(grid(), DynamicGridParams());
  const size_t wall = cellAt(grid(), 1.02, 0.5);
  g.beginUpdate(1.0);
  g.observeFree(wall);  // the wall was removed: the live scan saw through it
  g.endUpdate();
  const GridGeometry m = mapGeometry();
  const auto cells = mapCells(m);
  g.seedStatic(m, cells.data());
  EXPECT_NE(g.staticBands()[wall], 100) << "an observed cell is not overwritten by the prior";
  EXPECT_EQ(g.staticBands()[cellAt(grid(), 0.5, 0.5)], 0);
}

TEST(DynamicGridStaticPrior, ANewerMapReseedsWhatOnlyThePriorSaw)
{
  DynamicOccupancyGrid g(grid(), DynamicGridParams());
  const GridGeometry m = mapGeometry();
  auto cells = mapCells(m);
  g.seedStatic(m, cells.data());
  const size_t table = cellAt(grid(), 0.5, 0.5), scanned = cellAt(grid(), 0.7, 0.5);
  g.beginUpdate(1.0);
  g.observeHit(scanned);  // a scan sees something at 0.7 m
  g.endUpdate();
  // The mapper saw more: a table at 0.5 m and nothing at 0.7 m.
  cells[m.linear(m.cellOf(0.5, 0.5))] = 100;
  cells[m.linear(m.cellOf(0.7, 0.5))] = 0;
  g.seedStatic(m, cells.data());
  EXPECT_EQ(g.staticBands()[table], 100) << "seeded free by the older map, never scanned: re-seeded";
  EXPECT_GT(g.totalBands()[scanned], 0) << "the scan's evidence stays";
}

TEST(DynamicGridStaticPrior, AMapWhoseCoordinatesNoIntHoldsSeedsNothing)
{
  // A tiny resolution (a corrupt map header): the grid's cell centres lie ~1e13 map cells away.
  DynamicOccupancyGrid g(grid(), DynamicGridParams());
  GridGeometry m = mapGeometry();
  m.resolution_m = 1e-14;
  m.origin_x_m = m.origin_y_m = -1e-13;
  const auto cells = mapCells(mapGeometry());
  EXPECT_EQ(g.seedStatic(m, cells.data()), 0u);
  m = mapGeometry();
  m.origin_x_m = m.origin_y_m = 1e12;  // far away, in the other direction
  EXPECT_EQ(g.seedStatic(m, cells.data()), 0u);
}
