#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "v2x_perception/core/object_extractor.hpp"
#include "lidar_arc.hpp"

using namespace v2x_perception;
using v2x_perception::testing::lidarArc;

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
  ObjectExtractorParams params;
  params.object_radius_m = 0.0;  // the cells as seen (completion: the tests below)
  const auto objects = ObjectExtractor(params).extract(g, p);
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

namespace
{
GridGeometry wideGrid()
{
  GridGeometry g;
  g.resolution_m = 0.05;
  g.width = g.height = 400;  // 20 m x 20 m about the origin
  g.origin_x_m = g.origin_y_m = -10.0;
  return g;
}
}  // namespace

TEST(ObjectExtractor, aPedestriansArcIsCompletedAboutItsTrueCentre)
{
  // The near-side arc's centroid sits ~2 r / pi toward the sensor; the fitted disc does not.
  const GridGeometry g = wideGrid();
  const Eigen::Vector2d centre(1.03, -0.41);
  for (double dist : { 2.5, 5.0, 8.0 })
    for (double deg : { 0.0, 70.0, 135.0, 250.0 })
    {
      const Eigen::Vector2d sensor =
          centre + dist * Eigen::Vector2d(std::cos(deg * M_PI / 180.0), std::sin(deg * M_PI / 180.0));
      const auto objects = ObjectExtractor(ObjectExtractorParams()).extract(g, lidarArc(g, sensor, centre, 0.25));
      ASSERT_EQ(objects.size(), 1u) << "at " << dist << " m, " << deg << " deg";
      const DetectedObject& o = objects[0];
      ASSERT_TRUE(o.completed) << dist << " m, " << deg << " deg";
      EXPECT_LT((o.centroid_m - centre).norm(), 0.03) << dist << " m, " << deg << " deg";
      // The disc of a pedestrian: pi r^2 / res^2 ~ 79 cells, all within r of the centre.
      EXPECT_NEAR(static_cast<double>(o.footprint.size()), M_PI * 0.25 * 0.25 / (0.05 * 0.05), 12.0);
      for (const FootprintCell& c : o.footprint)
        EXPECT_LE(std::hypot(g.centreX(c.x) - o.centroid_m.x(), g.centreY(c.y) - o.centroid_m.y()), 0.25 + 1e-9);
      // The visible cells stay as seen, and their centroid is the biased one.
      double sx = 0.0, sy = 0.0, m = 0.0;
      for (const FootprintCell& c : o.cells)
      {
        sx += c.probability * g.centreX(c.x);
        sy += c.probability * g.centreY(c.y);
        m += c.probability;
      }
      EXPECT_GT((Eigen::Vector2d(sx / m, sy / m) - centre).norm(), 0.1);
    }
}

TEST(ObjectExtractor, withTheSensorsPositionArcsAreCompletedAwayFromIt)
{
  const GridGeometry g = wideGrid();
  const Eigen::Vector2d centre(1.03, -0.41), sensor(-3.0, 0.5);
  const ObjectExtractor ex{ ObjectExtractorParams() };
  // The whole arc: the fit, as without the sensor.
  const auto arc = ex.extract(g, lidarArc(g, sensor, centre, 0.25), &sensor);
  ASSERT_EQ(arc.size(), 1u);
  EXPECT_TRUE(arc[0].completed);
  EXPECT_LT((arc[0].centroid_m - centre).norm(), 0.03);
  // The cells on the other side of the same circle (as if seen from behind): no arc facing the
  // sensor, left as seen.
  const Eigen::Vector2d behind = 2.0 * centre - sensor;
  const auto back = ex.extract(g, lidarArc(g, behind, centre, 0.25), &sensor);
  ASSERT_EQ(back.size(), 1u);
  EXPECT_FALSE(back[0].completed);
  EXPECT_EQ(back[0].footprint.size(), back[0].cells.size());
  // Two cells (too few to fit): as seen, the centre 2 r / pi behind them, away from the sensor.
  std::vector<float> p(g.size(), 0.0f);
  const Eigen::Vector2d front = centre + 0.25 * (sensor - centre).normalized();
  const CellIndex c = g.cellOf(front.x(), front.y());
  p[g.linear(c)] = p[g.linear(c.x, c.y + 1)] = 0.875f;
  const auto piece = ex.extract(g, p, &sensor);
  ASSERT_EQ(piece.size(), 1u);
  EXPECT_FALSE(piece[0].completed);
  EXPECT_EQ(piece[0].footprint.size(), 2u);
  const Eigen::Vector2d seen(g.centreX(c.x), 0.5 * (g.centreY(c.y) + g.centreY(c.y + 1)));
  EXPECT_NEAR((piece[0].centroid_m - seen).norm(), 0.5 / M_PI, 1e-9);
  EXPECT_GT((piece[0].centroid_m - sensor).norm(), (seen - sensor).norm());
  // A filled disc (seen from all sides, or a synthetic grid): no arc, its centre its own.
  std::vector<float> blob(g.size(), 0.0f);
  for (int y = 0; y < g.height; ++y)
    for (int x = 0; x < g.width; ++x)
      if (std::hypot(g.centreX(x) - centre.x(), g.centreY(y) - centre.y()) <= 0.25)
        blob[g.linear(x, y)] = 0.875f;
  const auto filled = ex.extract(g, blob, &sensor);
  ASSERT_EQ(filled.size(), 1u);
  EXPECT_LT((filled[0].centroid_m - centre).norm(), 0.01);
}

TEST(ObjectExtractor, anArcBrokenByAGapIsOneObject)
{
  // A pole in front of the pedestrian hides the middle of its arc (~19 cm): two clusters, one
  // pedestrian (a 2.5 cm grid, so that each piece has enough cells to be fitted).
  GridGeometry g = wideGrid();
  g.resolution_m = 0.025;
  g.origin_x_m = g.origin_y_m = -5.0;
  const Eigen::Vector2d centre(0.0, 2.0), sensor(0.0, -1.5);
  const std::vector<float> p = lidarArc(g, sensor, centre, 0.25, 0.25, 12, 24);
  ObjectExtractorParams off;
  off.object_radius_m = 0.0;
  ASSERT_EQ(ObjectExtractor(off).extract(g, p).size(), 2u);
  const auto objects = ObjectExtractor(ObjectExtractorParams()).extract(g, p);
  ASSERT_EQ(objects.size(), 1u);
  EXPECT_TRUE(objects[0].completed);
  EXPECT_LT((objects[0].centroid_m - centre).norm(), 0.04);
}

TEST(ObjectExtractor, largerObjectsStayAsSeen)
{
  // A car's side, 2 m of cells in a row: no round object, the centroid and cells as seen.
  const GridGeometry g = wideGrid();
  std::vector<float> p(g.size(), 0.0f);
  for (int x = 100; x < 140; ++x)
    p[g.linear(x, 200)] = 0.875f;
  const auto objects = ObjectExtractor(ObjectExtractorParams()).extract(g, p);
  ASSERT_EQ(objects.size(), 1u);
  EXPECT_FALSE(objects[0].completed);
  EXPECT_EQ(objects[0].footprint.size(), objects[0].cells.size());
  EXPECT_NEAR(objects[0].centroid_m.x(), 0.5 * (g.centreX(100) + g.centreX(139)), 1e-9);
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
  p = ObjectExtractorParams();
  p.object_radius_m = -0.1;
  EXPECT_NE(p.validate().find("object_radius_m"), std::string::npos);
}
