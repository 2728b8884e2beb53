#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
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

// --- traverseRayLinear: the fast traversal must visit exactly traverseRay()'s cells -------------

namespace
{
using v2x_perception::clipSegmentToGrid;
using v2x_perception::traverseRayLinear;
using Linear = std::vector<size_t>;

Linear reference(double x0, double y0, double x1, double y1, int w, int h, bool* reached)
{
  Linear cells;
  *reached = traverseRay(x0, y0, x1, y1, w, h, [&cells, w](int x, int y, bool) {
    cells.push_back(static_cast<size_t>(y) * w + x);
    return true;
  });
  return cells;
}

Linear linear(double x0, double y0, double x1, double y1, int w, int h, bool* reached)
{
  Linear cells;
  *reached = traverseRayLinear(x0, y0, x1, y1, w, h, [&cells](size_t c) {
    cells.push_back(c);
    return true;
  });
  return cells;
}

// Rays of the kinds where rounding matters: through cell corners (integer and half-integer
// coordinates, 45 deg), along borders, axis-aligned, from outside the grid, and generic ones, on
// small, 800 x 800 and 4000 x 4000 grids (each of traverseRayLinear()'s loops).
struct RandomRays
{
  std::mt19937_64 rng{ 12345 };
  double uniform(double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng); }
  int integer(int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(rng); }
  void next(double& x0, double& y0, double& x1, double& y1, int& w, int& h)
  {
    w = h = 800;
    const int grid = integer(0, 9);
    if (grid == 0)
    {
      w = integer(1, 40);
      h = integer(1, 40);
    }
    else if (grid == 1)
      w = h = 4000;  // too many cells to pack e beside the cell index
    const int kind = integer(0, 7);
    auto coord = [&](int size) {
      switch (kind)
      {
        case 0:
          return static_cast<double>(integer(-5, size + 5));  // borders and corners
        case 1:
          return std::floor(uniform(-0.2, 1.2) * size) + 0.5;  // cell centres
        case 2:
          return std::floor(uniform(-0.2, 1.2) * size * 4) / 4;  // quarter cells
        default:
          return uniform(-0.2, 1.2) * size;
      }
    };
    x0 = coord(w);
    y0 = coord(h);
    x1 = coord(w);
    y1 = coord(h);
    if (kind == 3)  // 45 deg: a corner at every step
    {
      const double d = uniform(-200.0, 200.0);
      x1 = x0 + d;
      y1 = y0 + (integer(0, 1) ? d : -d);
    }
    else if (kind == 4)
      x1 = x0;
    else if (kind == 5)
      y1 = y0;
  }
};
}  // namespace

TEST(RayTraversalLinear, sameCellsAsTheReferenceOnRandomRays)
{
  RandomRays rays;
  size_t cells = 0;
  for (int i = 0; i < 200000; ++i)
  {
    double x0, y0, x1, y1;
    int w, h;
    rays.next(x0, y0, x1, y1, w, h);
    bool ref_reached = false, lin_reached = false;
    const Linear ref = reference(x0, y0, x1, y1, w, h, &ref_reached);
    ASSERT_EQ(linear(x0, y0, x1, y1, w, h, &lin_reached), ref) << x0 << " " << y0 << " -> " << x1 << " " << y1;
    ASSERT_EQ(lin_reached, ref_reached);
    cells += ref.size();
  }
  EXPECT_GT(cells, 10000000u);
}

TEST(RayTraversalLinear, stopsWhereTheVisitorSays)
{
  RandomRays rays;
  for (int i = 0; i < 20000; ++i)
  {
    double x0, y0, x1, y1;
    int w, h;
    rays.next(x0, y0, x1, y1, w, h);
    bool reached;
    const Linear ref = reference(x0, y0, x1, y1, w, h, &reached);
    if (ref.empty())
      continue;
    const size_t stop = static_cast<size_t>(rays.integer(0, static_cast<int>(ref.size()) - 1));
    Linear cells;
    const bool lin = traverseRayLinear(x0, y0, x1, y1, w, h, [&](size_t c) {
      cells.push_back(c);
      return cells.size() <= stop;
    });
    size_t n = 0;
    const bool r = traverseRay(x0, y0, x1, y1, w, h, [&](int, int, bool) { return ++n <= stop; });
    ASSERT_EQ(cells, Linear(ref.begin(), ref.begin() + stop + 1));
    ASSERT_EQ(lin, r);
  }
}

TEST(RayTraversalLinear, degenerateRaysFallBackToTheReference)
{
  bool a, b;
  // A slope too small to bound (crossing a border), far-away points, exact corners, a point.
  const double cases[][4] = { { 0.5, 2.0 - 1e-12, 9.5, 2.0 + 1e-12 }, { 3.0, 0.5, 3.0 + 1e-13, 9.5 },
                              { -1e12, -1e12 + 0.3, 1e12, 1e12 },       { 0.5, 0.5, 3.5, 3.5 },
                              { 3.0, 3.0, 7.0, 1.0 },                   { 4.2, 4.7, 4.2, 4.7 } };
  for (const auto& c : cases)
  {
    const Linear ref = reference(c[0], c[1], c[2], c[3], 10, 10, &a);
    EXPECT_EQ(linear(c[0], c[1], c[2], c[3], 10, 10, &b), ref) << c[0] << " " << c[1] << " " << c[2] << " " << c[3];
    EXPECT_EQ(a, b);
  }
}

TEST(RayTraversal, clippingSkipsOnlyDivisionsThatCannotMatter)
{
  // Liang-Barsky with every division, as before the shortcut.
  auto clipAll = [](double x0, double y0, double x1, double y1, int w, int h, double& t0, double& t1) {
    t0 = 0.0;
    t1 = 1.0;
    const double dx = x1 - x0, dy = y1 - y0;
    const double p[4] = { -dx, dx, -dy, dy };
    const double q[4] = { x0, w - x0, y0, h - y0 };
    for (int i = 0; i < 4; ++i)
    {
      if (p[i] == 0.0)
      {
        if (q[i] < 0.0)
          return false;
        continue;
      }
      const double r = q[i] / p[i];
      if (p[i] < 0.0)
        t0 = std::max(t0, r);
      else
        t1 = std::min(t1, r);
      if (t0 > t1)
        return false;
    }
    return true;
  };
  RandomRays rays;
  for (int i = 0; i < 200000; ++i)
  {
    double x0, y0, x1, y1, a0, a1, b0, b1;
    int w, h;
    rays.next(x0, y0, x1, y1, w, h);
    const bool a = clipAll(x0, y0, x1, y1, w, h, a0, a1);
    ASSERT_EQ(clipSegmentToGrid(x0, y0, x1, y1, w, h, b0, b1), a);
    if (a)
    {
      ASSERT_EQ(a0, b0);
      ASSERT_EQ(a1, b1);
    }
  }
}
