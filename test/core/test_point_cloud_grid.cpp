// PointCloudGridBuilder on generated 64-beam lidar clouds of a street with ground truth.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <set>
#include <stdexcept>

#include <pcl/common/transforms.h>

#include "synthetic_3d_scene.hpp"
#include "v2x_perception/core/point_cloud_grid.hpp"

using namespace v2x_perception;

namespace
{
GridGeometry streetGrid()
{
  GridGeometry g;
  g.resolution_m = 0.05;
  g.width = 800;
  g.height = 800;
  g.origin_x_m = -20.0;
  g.origin_y_m = -20.0;
  return g;
}

const double kLidar[3] = { 0.0, 0.0, 1.8 };

/*! Cells that hold noise-free obstacle surface points inside the obstacle height band. */
std::set<size_t> obstacleTruth(const std::vector<synthetic::LabelledPoint>& points, const GridGeometry& g,
                               const PointCloudGridParams& p)
{
  std::set<size_t> cells;
  for (const auto& lp : points)
  {
    const bool obstacle = lp.hit.kind == synthetic::Hit::kCylinder ||
                          (lp.hit.kind == synthetic::Hit::kBox && lp.hit.index > 0);  // box 0 = pavement
    if (!obstacle || lp.exact.z < p.min_obstacle_height_m + 0.05 || lp.exact.z > p.max_obstacle_height_m)
      continue;
    const CellIndex c = g.cellOf(lp.exact.x, lp.exact.y);
    if (g.contains(c))
      cells.insert(g.linear(c));
  }
  return cells;
}

bool anyWithin(const std::set<size_t>& cells, const GridGeometry& g, int x, int y, int radius)
{
  for (int dy = -radius; dy <= radius; ++dy)
    for (int dx = -radius; dx <= radius; ++dx)
      if (g.contains({ x + dx, y + dy }) && cells.count(g.linear(x + dx, y + dy)))
        return true;
  return false;
}

struct Scores
{
  double iou = 0.0;            //!< IoU with a one-cell tolerance (range noise straddles cell borders)
  size_t false_positives = 0;  //!< occupied cells more than two cells (0.1 m) from any true obstacle cell
};

Scores score(const std::vector<int8_t>& binary, const std::set<size_t>& truth, const GridGeometry& g)
{
  std::set<size_t> predicted;
  for (size_t i = 0; i < binary.size(); ++i)
    if (binary[i] == 100)
      predicted.insert(i);
  size_t tp = 0, fp = 0, fn = 0;
  Scores s;
  for (size_t i : predicted)
  {
    const int x = static_cast<int>(i % g.width), y = static_cast<int>(i / g.width);
    if (x < 2 || y < 2 || x >= g.width - 2 || y >= g.height - 2)
      continue;  // the truth of surfaces just outside the grid is not known
    anyWithin(truth, g, x, y, 1) ? ++tp : ++fp;
    s.false_positives += !anyWithin(truth, g, x, y, 2);
  }
  for (size_t i : truth)
    fn += !anyWithin(predicted, g, static_cast<int>(i % g.width), static_cast<int>(i / g.width), 1);
  s.iou = static_cast<double>(tp) / static_cast<double>(tp + fp + fn);
  return s;
}

int8_t cellAt(const PointCloudGridBuilder& b, double x, double y)
{
  return b.binary()[b.geometry().linear(b.geometry().cellOf(x, y))];
}
}  // namespace

TEST(PointCloudGrid, StreetSceneMarksObstaclesAndPedestriansButNotGroundOrKerb)
{
  const synthetic::Scene scene = synthetic::streetScene();
  const auto points = synthetic::spinningLidar(scene, kLidar);
  ASSERT_GT(points.size(), 80000u) << "a 64-beam cloud";
  const PointCloudGridParams params;
  PointCloudGridBuilder builder(streetGrid(), params);
  const auto& stats = builder.build(synthetic::toCloud(points), Eigen::Vector3f(0.f, 0.f, 1.8f));

  EXPECT_TRUE(stats.plane_found);
  EXPECT_NEAR(stats.ground_plane[3], 0.0, 0.03) << "the road plane z = 0";
  EXPECT_GT(stats.ground_plane[2], 0.999);
  EXPECT_GT(stats.ground_points, stats.obstacle_points);
  EXPECT_GT(stats.low_points, 0u) << "the pavement is seen (low, not obstacle)";

  const auto truth = obstacleTruth(points, builder.geometry(), params);
  const Scores s = score(builder.binary(), truth, builder.geometry());
  EXPECT_GT(s.iou, 0.9) << "occupied cells vs the obstacle surfaces the lidar sees";
  EXPECT_EQ(s.false_positives, 0u) << "ground, kerb and pavement must not be marked";

  // Every pedestrian is marked inside its footprint.
  for (const auto& c : scene.cylinders)
  {
    int marked = 0;
    for (double dy = -0.3; dy <= 0.3; dy += 0.05)
      for (double dx = -0.3; dx <= 0.3; dx += 0.05)
        marked += cellAt(builder, c.x + dx, c.y + dy) == 100;
    EXPECT_GE(marked, 4) << "pedestrian at (" << c.x << ", " << c.y << ")";
  }
  // The kerb line (y = 4 m) away from pedestrians is not an obstacle; the road before it is free.
  for (double x = -15.0; x <= 15.0; x += 0.5)
  {
    if (std::abs(x - 2.0) < 1.0)
      continue;
    EXPECT_NE(cellAt(builder, x, 4.0), 100) << "kerb at x=" << x;
  }
  EXPECT_EQ(cellAt(builder, 1.5, 1.0), 0) << "road between the lidar and the pedestrian is free";
  EXPECT_EQ(cellAt(builder, 0.0, 6.0), 0) << "pavement is free";
  // Behind the pedestrian at (3, 2), in its shadow, nothing is known.
  EXPECT_EQ(cellAt(builder, 4.5, 3.0), -1);
  // The building wall is occupied where the lidar sees it.
  EXPECT_EQ(cellAt(builder, 0.0, 8.02), 100);
}

TEST(PointCloudGrid, PlaneFitRemovesATiltedGroundThatAHeightBandCannot)
{
  // The vehicle pitches 4 deg: in the grid frame the ground rises 1.4 m over 20 m.
  const synthetic::Scene scene = synthetic::streetScene();
  const auto cloud = synthetic::toCloud(synthetic::spinningLidar(scene, kLidar));
  pcl::PointCloud<pcl::PointXYZ> tilted;
  const Eigen::Affine3f pitch(Eigen::AngleAxisf(static_cast<float>(4.0 * M_PI / 180.0), Eigen::Vector3f::UnitY()));
  pcl::transformPointCloud(cloud, tilted, pitch);
  const Eigen::Vector3f origin = pitch * Eigen::Vector3f(0.f, 0.f, 1.8f);

  PointCloudGridParams fit;
  fit.plane_search_band_m = 2.0;
  PointCloudGridBuilder with_fit(streetGrid(), fit);
  const auto& stats = with_fit.build(tilted, origin);
  ASSERT_TRUE(stats.plane_found);
  EXPECT_NEAR(std::acos(stats.ground_plane[2]) * 180.0 / M_PI, 4.0, 0.5) << "the fitted plane has the tilt";

  PointCloudGridParams band = fit;
  band.ground_removal = GroundRemoval::kHeightBand;
  PointCloudGridBuilder with_band(streetGrid(), band);
  with_band.build(tilted, origin);

  auto occupiedOnOpenRoad = [](const PointCloudGridBuilder& b) {
    int n = 0;  // the open road towards -x (the ground rises there), away from every obstacle
    for (double x = -19.0; x < -9.0; x += 0.05)
      for (double y = -1.0; y < 0.0; y += 0.05)
        n += cellAt(b, x, y) == 100;
    return n;
  };
  EXPECT_EQ(occupiedOnOpenRoad(with_fit), 0);
  EXPECT_GT(occupiedOnOpenRoad(with_band), 50) << "a fixed height band marks the tilted road";
}

TEST(PointCloudGrid, HeightBandWorksOnLevelGround)
{
  const synthetic::Scene scene = synthetic::streetScene();
  const auto points = synthetic::spinningLidar(scene, kLidar);
  PointCloudGridParams params;
  params.ground_removal = GroundRemoval::kHeightBand;
  PointCloudGridBuilder builder(streetGrid(), params);
  const auto& stats = builder.build(synthetic::toCloud(points), Eigen::Vector3f(0.f, 0.f, 1.8f));
  EXPECT_FALSE(stats.plane_found);
  const Scores s = score(builder.binary(), obstacleTruth(points, builder.geometry(), params), builder.geometry());
  EXPECT_GT(s.iou, 0.9);
  EXPECT_EQ(s.false_positives, 0u);
}

TEST(PointCloudGrid, SkipsInvalidPointsAndHandlesEmptyClouds)
{
  PointCloudGridBuilder builder(streetGrid(), PointCloudGridParams());
  pcl::PointCloud<pcl::PointXYZ> cloud;
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  cloud.push_back(pcl::PointXYZ(nan, 0.f, 0.f));
  cloud.push_back(pcl::PointXYZ(1.f, inf, 0.f));
  cloud.push_back(pcl::PointXYZ(500.f, 0.f, 1.f));  // beyond max_range_m
  cloud.push_back(pcl::PointXYZ(2.f, 0.f, 1.f));     // an obstacle point
  const auto& stats = builder.build(cloud, Eigen::Vector3f(0.f, 0.f, 1.8f));
  EXPECT_EQ(stats.input_points, 4u);
  EXPECT_EQ(stats.invalid_points, 3u);
  EXPECT_EQ(stats.obstacle_points, 1u);
  EXPECT_EQ(cellAt(builder, 2.0, 0.0), 100);
  EXPECT_EQ(cellAt(builder, 1.0, 0.0), 0) << "free up to the obstacle";

  builder.build(pcl::PointCloud<pcl::PointXYZ>(), Eigen::Vector3f(0.f, 0.f, 1.8f));
  for (int8_t c : builder.binary())
    ASSERT_EQ(c, -1) << "an empty cloud knows nothing (and keeps nothing of the last one)";
}

TEST(PointCloudGrid, SyntheticScanSeesThePedestrianInTheSensorFrame)
{
  const synthetic::Scene scene = synthetic::streetScene();
  const auto cloud = synthetic::toCloud(synthetic::spinningLidar(scene, kLidar));
  PointCloudGridBuilder builder(streetGrid(), PointCloudGridParams());
  builder.build(cloud, Eigen::Vector3f(0.f, 0.f, 1.8f));

  SyntheticScanParams scan;
  scan.angle_max_rad = M_PI - scan.angle_increment_rad;
  ASSERT_EQ(scan.validate(), "");
  // The sensor frame is yawed +90 deg against the grid: grid angle a appears at a - 90 deg.
  const Eigen::Affine3f sensor_in_grid = Eigen::Translation3f(0.f, 0.f, 1.8f) *
                                         Eigen::AngleAxisf(static_cast<float>(M_PI / 2), Eigen::Vector3f::UnitZ());
  std::vector<float> ranges;
  builder.syntheticScan(scan, sensor_in_grid.inverse(), ranges);
  ASSERT_EQ(ranges.size(), 720u);
  auto beamOf = [&](double angle) {
    return static_cast<size_t>(std::lround((angle - scan.angle_min_rad) / scan.angle_increment_rad));
  };
  const double expected = std::hypot(3.0, 2.0) - 0.25;
  EXPECT_NEAR(ranges[beamOf(std::atan2(2.0, 3.0) - M_PI / 2)], expected, 0.1) << "pedestrian at (3, 2)";
  // Straight along the road towards -x (sensor angle +90 deg): no obstacle within 20 m.
  const float open_road = ranges[beamOf(M_PI / 2)];
  EXPECT_TRUE(std::isinf(open_road) || open_road > 20.0f) << open_road;
}

TEST(PointCloudGrid, RejectsInvalidParameters)
{
  PointCloudGridParams p;
  p.max_obstacle_height_m = 0.1;
  EXPECT_THROW(PointCloudGridBuilder(streetGrid(), p), std::invalid_argument);
  p = PointCloudGridParams();
  p.free_space_bin_deg = 0.0;
  EXPECT_THROW(PointCloudGridBuilder(streetGrid(), p), std::invalid_argument);
  EXPECT_THROW(PointCloudGridBuilder(GridGeometry(), PointCloudGridParams()), std::invalid_argument);
  SyntheticScanParams s;
  s.angle_increment_rad = 0.0;
  EXPECT_NE(s.validate(), "");
}
