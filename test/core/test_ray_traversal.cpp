#include <gtest/gtest.h>

#include <utility>
#include <vector>

#include "v2x_perception/core/ray_traversal.hpp"

using v2x_perception::traverseRay;
using Cells = std::vector<std::pair<int, int>>;

namespace
{
// Cells visited from (x0, y0) to (x1, y1) in grid units on a w x h grid, and whether the end was reached.
Cells walk(double x0, double y0, double x1, double y1, int w = 10, int h = 10, bool* reached = nullptr)
{
  Cells cells;
  const bool r = traverseRay(x0, y0, x1, y1, w, h, [&cells](int x, int y, bool) {
    cells.emplace_back(x, y);
    return true;
  });
  if (reached)
    *reached = r;
  return cells;
}
}  // namespace

TEST(RayTraversal, axisAlignedPositiveX)
{
  bool reached = false;
  EXPECT_EQ(walk(0.5, 0.5, 4.5, 0.5, 10, 10, &reached), (Cells{ { 0, 0 }, { 1, 0 }, { 2, 0 }, { 3, 0 }, { 4, 0 } }));
  EXPECT_TRUE(reached);
}

TEST(RayTraversal, axisAlignedNegativeY)
{
  EXPECT_EQ(walk(2.5, 4.2, 2.5, 1.7), (Cells{ { 2, 4 }, { 2, 3 }, { 2, 2 }, { 2, 1 } }));
}

TEST(RayTraversal, singleCell)
{
  EXPECT_EQ(walk(3.2, 3.2, 3.8, 3.9), (Cells{ { 3, 3 } }));
}

TEST(RayTraversal, exactDiagonalStepsThroughCorners)
{
  // 45 deg through cell corners: only the diagonal cells (side cells touched in one point only).
  EXPECT_EQ(walk(0.5, 0.5, 3.5, 3.5), (Cells{ { 0, 0 }, { 1, 1 }, { 2, 2 }, { 3, 3 } }));
  EXPECT_EQ(walk(3.5, 3.5, 0.5, 0.5), (Cells{ { 3, 3 }, { 2, 2 }, { 1, 1 }, { 0, 0 } }));
}

TEST(RayTraversal, shallowLineVisitsEveryCrossedCell)
{
  // From (0.5, 0.5) to (4.5, 1.5): slope 1/4 crosses y = 1 at x = 2.5, inside column 2.
  EXPECT_EQ(walk(0.5, 0.5, 4.5, 1.5), (Cells{ { 0, 0 }, { 1, 0 }, { 2, 0 }, { 2, 1 }, { 3, 1 }, { 4, 1 } }));
}

TEST(RayTraversal, steepLineNegativeDirection)
{
  // From (2.7, 5.5) to (1.2, 0.5): x crosses 2 at t = 0.7/1.5 -> y = 5.5 - 5*0.4667 = 3.167.
  EXPECT_EQ(walk(2.7, 5.5, 1.2, 0.5), (Cells{ { 2, 5 }, { 2, 4 }, { 2, 3 }, { 1, 3 }, { 1, 2 }, { 1, 1 }, { 1, 0 } }));
}

TEST(RayTraversal, endOnCellBorderBelongsToTheUpperCell)
{
  // Ending exactly on x = 3 (a border): the end point belongs to cell 3.
  EXPECT_EQ(walk(0.5, 0.5, 3.0, 0.5), (Cells{ { 0, 0 }, { 1, 0 }, { 2, 0 }, { 3, 0 } }));
  // Negative direction ending on x = 3: cell 3 is the end cell, cell 2 is never entered.
  EXPECT_EQ(walk(5.5, 0.5, 3.0, 0.5), (Cells{ { 5, 0 }, { 4, 0 }, { 3, 0 } }));
}

TEST(RayTraversal, startOnCellBorder)
{
  EXPECT_EQ(walk(2.0, 0.5, 4.5, 0.5), (Cells{ { 2, 0 }, { 3, 0 }, { 4, 0 } }));
}

TEST(RayTraversal, beamLeavingTheGridStopsAtTheBorder)
{
  bool reached = true;
  EXPECT_EQ(walk(7.5, 0.5, 14.0, 0.5, 10, 10, &reached), (Cells{ { 7, 0 }, { 8, 0 }, { 9, 0 } }));
  EXPECT_FALSE(reached);
  // Leaving through the bottom in negative y.
  EXPECT_EQ(walk(0.5, 1.5, 0.5, -3.0, 10, 10, &reached), (Cells{ { 0, 1 }, { 0, 0 } }));
  EXPECT_FALSE(reached);
}

TEST(RayTraversal, beamFromOutsideEntersTheGrid)
{
  bool reached = false;
  EXPECT_EQ(walk(-3.5, 0.5, 1.5, 0.5, 10, 10, &reached), (Cells{ { 0, 0 }, { 1, 0 } }));
  EXPECT_TRUE(reached);
  EXPECT_TRUE(walk(-3.5, -3.5, -1.0, 5.0).empty());
}

TEST(RayTraversal, cellCountMatchesBorderCrossings)
{
  // A generic ray visits 1 + (x borders crossed) + (y borders crossed) cells, all 4-connected.
  const double x0 = 0.3, y0 = 0.6, x1 = 8.9, y1 = 5.1;
  const Cells cells = walk(x0, y0, x1, y1);
  EXPECT_EQ(cells.size(), 1u + 8u + 5u);
  for (size_t i = 1; i < cells.size(); ++i)
    EXPECT_EQ(std::abs(cells[i].first - cells[i - 1].first) + std::abs(cells[i].second - cells[i - 1].second), 1);
  EXPECT_EQ(cells.back(), std::make_pair(8, 5));
}

TEST(RayTraversal, visitorCanStopEarly)
{
  int n = 0;
  traverseRay(0.5, 0.5, 9.5, 0.5, 10, 10, [&n](int, int, bool) { return ++n < 3; });
  EXPECT_EQ(n, 3);
}
