#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "v2x_perception/core/object_extractor.hpp"

using namespace v2x_perception;

namespace
{
GridGeometry grid()
{
  GridGeometry g;
  g.resolution_m = 0.05;
  g.width = 60;
  g.height = 40;
  g.origin_x_m = -1.0;
  g.origin_y_m = 2.0;
  return g;
}
}  // namespace

TEST(ObjectExtractor, separatesClustersAndComputesWeightedCentroid)
{
  const GridGeometry g = grid();
  std::vector<float> p(g.size(), 0.0f);
  // Object A: 3x2 block, one cell stronger; object B: a 2-cell bar far away; a lone cell (noise).
  for (int y = 10; y < 12; ++y)
    for (int x = 5; x < 8; ++x)
      p[g.linear(x, y)] = 0.8f;
  p[g.linear(7, 11)] = 1.0f;
  p[g.linear(40, 30)] = p[g.linear(41, 30)] = 0.5f;
  p[g.linear(20, 20)] = 0.9f;
  p[g.linear(30, 5)] = 0.39f;  // below the seed probability
  p[g.linear(31, 5)] = std::numeric_limits<float>::quiet_NaN();
  const auto objects = ObjectExtractor(ObjectExtractorParams()).extract(g, p);
  ASSERT_EQ(objects.size(), 2u);
  const DetectedObject& a = objects[0];
  ASSERT_EQ(a.cells.size(), 6u);
  EXPECT_NEAR(a.mass, 5 * 0.8 + 1.0, 1e-5);
  double ex = 0, ey = 0;
  for (const auto& c : a.cells)
  {
    ex += c.probability * g.centreX(c.x);
    ey += c.probability * g.centreY(c.y);
  }
  EXPECT_NEAR(a.centroid_m.x(), ex / a.mass, 1e-9);
  EXPECT_NEAR(a.centroid_m.y(), ey / a.mass, 1e-9);
  // Stronger cell at the upper right pulls the centroid there.
  EXPECT_GT(a.centroid_m.x(), g.centreX(6));
  EXPECT_GT(a.centroid_m.y(), 0.5 * (g.centreY(10) + g.centreY(11)));
  // Covariance: wider in x (3 cells) than y (2 cells), at least the cell extent.
  EXPECT_GT(a.covariance_m2(0, 0), a.covariance_m2(1, 1));
  EXPECT_GE(a.covariance_m2(1, 1), g.resolution_m * g.resolution_m / 12.0);
  EXPECT_NEAR(objects[1].centroid_m.x(), 0.5 * (g.centreX(40) + g.centreX(41)), 1e-9);
  EXPECT_NEAR(objects[1].centroid_m.y(), g.centreY(30), 1e-9);
}

TEST(ObjectExtractor, connectivityDecidesDiagonalNeighbours)
{
  const GridGeometry g = grid();
  std::vector<float> p(g.size(), 0.0f);
  p[g.linear(3, 3)] = p[g.linear(4, 4)] = p[g.linear(5, 5)] = 0.9f;
  ObjectExtractorParams params;
  params.min_cells = 1;
  params.max_gap_cells = 0;
  EXPECT_EQ(ObjectExtractor(params).extract(g, p).size(), 1u);
  params.connectivity = 4;
  EXPECT_EQ(ObjectExtractor(params).extract(g, p).size(), 3u);
}

TEST(ObjectExtractor, gapsUpToMaxGapCellsAreBridged)
{
  // A lidar arc: single echoes two or three empty cells apart.
  const GridGeometry g = grid();
  std::vector<float> p(g.size(), 0.0f);
  p[g.linear(10, 10)] = p[g.linear(13, 10)] = p[g.linear(16, 11)] = 0.9f;  // gaps of 2 cells
  p[g.linear(30, 10)] = p[g.linear(34, 10)] = 0.9f;                        // gap of 3 cells
  ObjectExtractorParams params;
  params.min_cells = 1;
  params.max_gap_cells = 2;
  const auto objects = ObjectExtractor(params).extract(g, p);
  ASSERT_EQ(objects.size(), 3u);
  EXPECT_EQ(objects[0].cells.size(), 3u);  // only the seed cells, not the bridging ones
  params.max_gap_cells = 3;
  EXPECT_EQ(ObjectExtractor(params).extract(g, p).size(), 2u);
  params.max_gap_cells = 1;
  EXPECT_EQ(ObjectExtractor(params).extract(g, p).size(), 5u);
}

TEST(ObjectExtractor, emptyOrMismatchedInputGivesNoObjects)
{
  const GridGeometry g = grid();
  const ObjectExtractor ex{ ObjectExtractorParams() };
  EXPECT_TRUE(ex.extract(g, std::vector<float>(g.size(), 0.0f)).empty());
  EXPECT_TRUE(ex.extract(g, std::vector<float>(g.size() - 1, 1.0f)).empty());
}

TEST(ObjectExtractor, validateNamesTheField)
{
  ObjectExtractorParams p;
  p.connectivity = 6;
  EXPECT_NE(p.validate().find("connectivity"), std::string::npos);
  EXPECT_THROW(ObjectExtractor{ p }, std::invalid_argument);
  p = ObjectExtractorParams();
  p.seed_probability = 0.0;
  EXPECT_NE(p.validate().find("seed_probability"), std::string::npos);
}
