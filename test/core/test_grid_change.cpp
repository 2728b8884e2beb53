#include <gtest/gtest.h>

#include <cstdint>
#include <random>
#include <vector>

#include "v2x_perception/core/grid_change.hpp"

using namespace v2x_perception;

namespace
{
// The window by definition: min/max over every differing cell.
CellWindow bruteForce(const std::vector<int8_t>& a, const std::vector<int8_t>& b, int w, int h)
{
  int x0 = w, x1 = -1, y0 = h, y1 = -1;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      if (a[y * w + x] != b[y * w + x])
      {
        x0 = std::min(x0, x);
        x1 = std::max(x1, x);
        y0 = std::min(y0, y);
        y1 = std::max(y1, y);
      }
  CellWindow r;
  if (x1 < 0)
    return r;
  r.x = x0;
  r.y = y0;
  r.width = x1 - x0 + 1;
  r.height = y1 - y0 + 1;
  return r;
}
}  // namespace

TEST(GridChange, EqualGridsGiveAnEmptyWindow)
{
  const std::vector<int8_t> a(40 * 30, 20);
  EXPECT_TRUE(changedWindow(a.data(), a.data(), 40, 30).empty());
  EXPECT_TRUE(changedWindow(a.data(), a.data(), 0, 0).empty());
}

TEST(GridChange, SingleCellsAtTheCornersAndEdges)
{
  const int w = 17, h = 9;
  const std::vector<int8_t> a(w * h, 0);
  for (int y : { 0, 4, h - 1 })
    for (int x : { 0, 8, w - 1 })
    {
      std::vector<int8_t> b = a;
      b[y * w + x] = 100;
      const CellWindow c = changedWindow(a.data(), b.data(), w, h);
      EXPECT_EQ(c.x, x);
      EXPECT_EQ(c.y, y);
      EXPECT_EQ(c.width, 1);
      EXPECT_EQ(c.height, 1);
    }
}

TEST(GridChange, TwoCornersSpanTheWholeGrid)
{
  const int w = 12, h = 7;
  std::vector<int8_t> a(w * h, -1), b = a;
  b[w - 1] = 40;                  // bottom-right
  b[(h - 1) * w] = 70;            // top-left
  const CellWindow c = changedWindow(a.data(), b.data(), w, h);
  EXPECT_EQ(c.x, 0);
  EXPECT_EQ(c.y, 0);
  EXPECT_EQ(c.width, w);
  EXPECT_EQ(c.height, h);
}

TEST(GridChange, RandomChangesMatchTheDefinitionAndTheWindowRebuildsTheGrid)
{
  std::mt19937 rng(19);
  for (int round = 0; round < 200; ++round)
  {
    const int w = 1 + static_cast<int>(rng() % 90), h = 1 + static_cast<int>(rng() % 60);
    std::vector<int8_t> a(w * h);
    for (auto& v : a)
      v = static_cast<int8_t>(rng() % 5 * 20);
    std::vector<int8_t> b = a;
    const int changes = static_cast<int>(rng() % 6);  // 0 changes included
    for (int k = 0; k < changes; ++k)
      b[rng() % b.size()] = -1;
    const CellWindow c = changedWindow(a.data(), b.data(), w, h);
    const CellWindow ref = bruteForce(a, b, w, h);
    ASSERT_EQ(c.empty(), ref.empty()) << "round " << round;
    if (ref.empty())
      continue;
    EXPECT_EQ(c.x, ref.x);
    EXPECT_EQ(c.y, ref.y);
    EXPECT_EQ(c.width, ref.width);
    EXPECT_EQ(c.height, ref.height);
    // A receiver holding `a` that copies the window out of `b` holds `b`.
    std::vector<int8_t> r = a;
    for (int y = c.y; y < c.y + c.height; ++y)
      for (int x = c.x; x < c.x + c.width; ++x)
        r[y * w + x] = b[y * w + x];
    EXPECT_EQ(r, b) << "round " << round;
  }
}
