#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "v2x_perception/core/binary_grid_converter.hpp"
#include "v2x_perception/core/log_odds.hpp"

using namespace v2x_perception;

namespace
{
GridGeometry geometry(int w, int h, double ox = 0.0, double oy = 0.0, double res = 0.05)
{
  GridGeometry g;
  g.resolution_m = res;
  g.width = w;
  g.height = h;
  g.origin_x_m = ox;
  g.origin_y_m = oy;
  return g;
}

BinaryGridParams noSpread()
{
  BinaryGridParams p;
  p.spatial_sigma_m = 0.0;
  p.compute_percent = true;
  return p;
}
}  // namespace

TEST(BinaryGridConverter, evidenceAccumulatesPerMap)
{
  BinaryGridConverter conv(noSpread());
  const GridGeometry g = geometry(3, 1);
  const std::vector<int8_t> map{ 100, 0, -1 };
  conv.update(g, map.data(), map.size());
  EXPECT_NEAR(conv.temporalProbability(0), 0.8, 1e-6);
  EXPECT_NEAR(conv.temporalProbability(1), 0.05, 1e-6);
  EXPECT_TRUE(std::isnan(conv.temporalProbability(2)));
  EXPECT_EQ(conv.bands(), (std::vector<int8_t>{ 100, 0, -1 }));
  conv.update(g, map.data(), map.size());
  EXPECT_NEAR(conv.temporalProbability(0), probability(2 * logOdds(0.8)), 1e-5);
  EXPECT_NEAR(conv.temporalProbability(1), 0.02, 1e-6);  // clamped at min_probability
  // A wall cell that Gmapping moved away falls back through the bands.
  const std::vector<int8_t> moved{ 0, 0, -1 };
  conv.update(g, moved.data(), moved.size());
  EXPECT_EQ(conv.bands()[0], 70);
  conv.update(g, moved.data(), moved.size());
  EXPECT_EQ(conv.bands()[0], 0);
  EXPECT_EQ(conv.percent()[0], static_cast<int8_t>(std::lround(100 * conv.temporalProbability(0))));
}

TEST(BinaryGridConverter, clampingKeepsEvidenceChangeable)
{
  BinaryGridConverter conv(noSpread());
  const GridGeometry g = geometry(1, 1);
  const std::vector<int8_t> occ{ 100 }, free{ 0 };
  for (int i = 0; i < 100; ++i)
    conv.update(g, occ.data(), 1);
  EXPECT_NEAR(conv.temporalProbability(0), 0.98, 1e-5);
  conv.update(g, free.data(), 1);
  EXPECT_LT(conv.temporalProbability(0), 0.75);
}

TEST(BinaryGridConverter, paperEncodingTreatsMinusOneAsNotOccupiedOnceKnown)
{
  BinaryGridParams p = noSpread();
  p.encoding = BinaryGridEncoding::kPaper;
  BinaryGridConverter conv(p);
  const GridGeometry g = geometry(2, 1);
  const std::vector<int8_t> a{ 100, -1 }, b{ -1, -1 }, zero{ 0, -1 };
  conv.update(g, a.data(), 2);
  EXPECT_EQ(conv.bands(), (std::vector<int8_t>{ 100, -1 }));
  conv.update(g, b.data(), 2);
  EXPECT_LT(conv.temporalProbability(0), 0.8f);
  EXPECT_TRUE(std::isnan(conv.temporalProbability(1)));  // never occupied: stays unknown
  EXPECT_NE(conv.validate(g, zero.data(), 2), "");       // 0 is not a value of the paper encoding
}

TEST(BinaryGridConverter, rejectsBadGrids)
{
  BinaryGridConverter conv{ BinaryGridParams() };
  const GridGeometry g = geometry(2, 2);
  const std::vector<int8_t> probs{ 100, 37, 0, -1 };
  const std::string err = conv.validate(g, probs.data(), probs.size());
  EXPECT_NE(err.find("37 at index 1"), std::string::npos) << err;
  const std::vector<int8_t> short_map{ 100, 0, 0 };
  EXPECT_NE(conv.validate(g, short_map.data(), short_map.size()).find("expected 4"), std::string::npos);
  EXPECT_THROW(conv.update(g, probs.data(), probs.size()), std::invalid_argument);
  BinaryGridParams bad;
  bad.free_probability = 0.6;
  EXPECT_THROW(BinaryGridConverter{ bad }, std::invalid_argument);
}

TEST(BinaryGridConverter, isolatedDetectionShowsThePapersRings)
{
  BinaryGridConverter conv{ BinaryGridParams() };  // sigma 1.25 cells
  const int n = 15, c = 7;
  const GridGeometry g = geometry(n, n);
  std::vector<int8_t> map(n * n, 0);
  map[g.linear(c, c)] = 100;
  conv.update(g, map.data(), map.size());
  auto band = [&](int dx, int dy) { return conv.bands()[g.linear(c + dx, c + dy)]; };
  EXPECT_EQ(band(0, 0), 100);
  EXPECT_EQ(band(1, 0), 70);
  EXPECT_EQ(band(0, -1), 70);
  EXPECT_EQ(band(2, 0), 40);
  EXPECT_EQ(band(2, 1), 20);
  EXPECT_EQ(band(3, 0), 0);
  EXPECT_EQ(band(5, 5), 0);
  // Rings are symmetric.
  for (int dx = -4; dx <= 4; ++dx)
    for (int dy = -4; dy <= 4; ++dy)
      EXPECT_EQ(band(dx, dy), band(dy, -dx)) << dx << "," << dy;
}

TEST(BinaryGridConverter, separableKernelEqualsTheBruteForceMaximum)
{
  BinaryGridParams p;
  p.compute_percent = true;
  BinaryGridConverter conv(p);
  const int w = 40, h = 30;
  const GridGeometry g = geometry(w, h);
  std::mt19937 rng(7);
  std::vector<int8_t> map(w * h);
  const int8_t values[3] = { 100, 0, -1 };
  std::discrete_distribution<int> pick({ 0.05, 0.75, 0.2 });
  for (int k = 0; k < 3; ++k)
  {
    for (auto& v : map)
      v = values[pick(rng)];
    conv.update(g, map.data(), map.size());
  }
  const double s = p.spatial_sigma_m / g.resolution_m;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
    {
      const float own = conv.temporalProbability(g.linear(x, y));
      float best = 0.0f;
      for (int yy = 0; yy < h; ++yy)
        for (int xx = 0; xx < w; ++xx)
        {
          const float q = conv.temporalProbability(g.linear(xx, yy));
          if (!(q >= 0.1f))
            continue;
          const double d2 = (xx - x) * (xx - x) + (yy - y) * (yy - y);
          best = std::max(best, static_cast<float>(q * std::exp(-0.5 * d2 / (s * s))));
        }
      // The kernel is truncated where it can no longer lift a cell into a band (below 0.1).
      if (best < 0.1f)
        best = 0.0f;
      best = std::max(best, std::isnan(own) ? 0.0f : own);
      const bool known = !std::isnan(own) || best >= 0.1f;
      if (!known)
      {
        EXPECT_EQ(conv.bands()[g.linear(x, y)], -1);
        continue;
      }
      const ProbabilityBands bands;
      EXPECT_EQ(conv.bands()[g.linear(x, y)], bands.quantize(best)) << x << "," << y << " p=" << best;
      EXPECT_NEAR(conv.percent()[g.linear(x, y)], 100.0 * best, 0.51) << x << "," << y;
    }
}

TEST(BinaryGridConverter, growthAndShiftKeepEvidenceByWorldPosition)
{
  BinaryGridConverter conv(noSpread());
  const GridGeometry g0 = geometry(4, 4, 0.0, 0.0);
  std::vector<int8_t> map(16, -1);
  map[g0.linear(1, 2)] = 100;  // world cell centre (0.075, 0.125)
  map[g0.linear(3, 3)] = 0;
  conv.update(g0, map.data(), map.size());
  conv.update(g0, map.data(), map.size());
  const float p_wall = conv.temporalProbability(g0.linear(1, 2));
  // Gmapping grows the map to the lower left by 2 x 3 cells and to the right by 4.
  const GridGeometry g1 = geometry(10, 7, -0.10, -0.15);
  const std::vector<int8_t> unknown(g1.size(), -1);
  conv.update(g1, unknown.data(), unknown.size());
  EXPECT_FLOAT_EQ(conv.temporalProbability(g1.linear(3, 5)), p_wall);
  EXPECT_LT(conv.temporalProbability(g1.linear(5, 6)), 0.1f);
  EXPECT_TRUE(std::isnan(conv.temporalProbability(g1.linear(0, 0))));
  EXPECT_EQ(conv.bands()[g1.linear(3, 5)], 100);
  // Resolution change: nearest-neighbour resampling on cell centres.
  const GridGeometry g2 = geometry(20, 14, -0.10, -0.15, 0.025);
  const std::vector<int8_t> unknown2(g2.size(), -1);
  conv.update(g2, unknown2.data(), unknown2.size());
  for (int dy = 0; dy < 2; ++dy)
    for (int dx = 0; dx < 2; ++dx)
      EXPECT_FLOAT_EQ(conv.temporalProbability(g2.linear(6 + dx, 10 + dy)), p_wall);
  EXPECT_TRUE(std::isnan(conv.temporalProbability(g2.linear(8, 10))));
}
