#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include <Eigen/Dense>

#include "v2x_perception/core/v2x_object_fusion.hpp"

using namespace v2x_perception;

namespace
{
GridGeometry grid()
{
  GridGeometry g;
  g.resolution_m = 0.05;
  g.width = 200;
  g.height = 200;
  g.origin_x_m = -5.0;
  g.origin_y_m = -5.0;
  return g;
}

V2XObjectInput report(const std::string& key, double t, double x, double y, double vx = 0.0, double vy = 0.0,
                      double std_m = 0.1)
{
  V2XObjectInput r;
  r.key = key;
  r.measurement_time_s = t;
  r.position_m = { x, y };
  r.position_covariance_m2 = std_m * std_m * Eigen::Matrix2d::Identity();
  r.velocity_mps = { vx, vy };
  r.velocity_covariance_m2ps2 = 0.01 * Eigen::Matrix2d::Identity();
  r.classification = ObjectClass::kPedestrian;
  return r;
}

Track lidarTrack(uint32_t id, double x, double y, TrackState state = TrackState::kConfirmed)
{
  return Track{ id, state, ConstantVelocityFilter({ x, y }, 0.01 * Eigen::Matrix2d::Identity(), 1.0, 0.0), 1, 0, 0.0,
                0.0, DetectedObject{}, {} };
}

PredictionObject lidarObject(const Track& t)
{
  PredictionObject o;
  o.cells = { { 100, 100, 0.875f } };
  o.velocity_mps = t.filter.velocity();
  o.position_covariance_m2 = t.filter.positionCovariance();
  o.velocity_covariance_m2ps2 = t.filter.velocityCovariance();
  return o;
}
}  // namespace

TEST(V2XObjectFusion, unassociatedReportBecomesV2XObjectWithClassFootprintAndCovariance)
{
  V2XObjectFusion f{ V2XObjectFusionParams{} };
  f.addReports({ report("100:7", 1.0, 2.0, 1.0, 0.0, 1.0, 0.2) });
  const std::vector<FusedObject> out = f.fuse(1.5, grid(), {}, {});
  ASSERT_EQ(out.size(), 1u);
  const FusedObject& o = out[0];
  EXPECT_EQ(o.source, kSourceV2X);
  EXPECT_GE(o.id, 0x80000000u);
  EXPECT_EQ(o.classification, ObjectClass::kPedestrian);
  ASSERT_EQ(o.v2x_source_ids.size(), 1u);
  EXPECT_EQ(o.v2x_source_ids[0], "100:7");
  // Moved to the grid stamp by its velocity: 0.5 s at 1 m/s.
  EXPECT_NEAR(o.position_m.x(), 2.0, 1e-12);
  EXPECT_NEAR(o.position_m.y(), 1.5, 1e-12);
  // The spread is the reported covariance, grown over the 0.5 s.
  const double expected = 0.04 + 0.25 * 0.01 + 0.5 * 0.125 / 3.0;
  EXPECT_NEAR(o.prediction.position_covariance_m2(0, 0), expected, 1e-12);
  EXPECT_NEAR(o.prediction.position_covariance_m2(0, 1), 0.0, 1e-12);
  EXPECT_NEAR(o.prediction.velocity_mps.y(), 1.0, 1e-12);
  // Pedestrian prior 0.5 m: a disc of about pi 0.25^2 / 0.05^2 = 79 cells, centred exactly.
  EXPECT_NEAR(static_cast<double>(o.prediction.cells.size()), 78.5, 8.0);
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  const GridGeometry g = grid();
  for (const FootprintCell& c : o.prediction.cells)
  {
    mean += Eigen::Vector2d(g.centreX(c.x), g.centreY(c.y));
    EXPECT_FLOAT_EQ(c.probability, 0.9f);
  }
  mean /= static_cast<double>(o.prediction.cells.size());
  EXPECT_NEAR((mean + o.prediction.offset_m - o.position_m).norm(), 0.0, 1e-9);
}

TEST(V2XObjectFusion, reportNearALidarTrackIsFusedNotDuplicated)
{
  V2XObjectFusion f{ V2XObjectFusionParams{} };
  V2XObjectInput r = report("100:7", 1.0, 1.1, 0.0, 0.0, 1.0);
  r.source_ids = { "2:5", "3:9" };
  f.addReports({ r });
  const Track t = lidarTrack(4, 1.0, 0.0, TrackState::kTentative);
  const std::vector<FusedObject> out = f.fuse(1.0, grid(), { t }, { lidarObject(t) });
  ASSERT_EQ(out.size(), 1u);
  const FusedObject& o = out[0];
  EXPECT_EQ(o.id, 4u);
  EXPECT_EQ(o.source, kSourceLidar | kSourceV2X);
  EXPECT_EQ(o.state, TrackState::kConfirmed);  // a tentative track that V2X confirms
  EXPECT_EQ(o.v2x_source_ids, (std::vector<std::string>{ "2:5", "3:9" }));
  EXPECT_EQ(o.classification, ObjectClass::kPedestrian);
  // Between the two, and no less certain than the better one in volume.
  EXPECT_GT(o.position_m.x(), 1.0);
  EXPECT_LT(o.position_m.x(), 1.1);
  EXPECT_LE(o.prediction.position_covariance_m2.determinant(), 0.01 * 0.01 + 1e-12);
  // The lidar's footprint, moved with the fused centre; the V2X velocity dominates the prior.
  EXPECT_EQ(o.prediction.cells.size(), 1u);
  EXPECT_NEAR(o.prediction.offset_m.x(), o.position_m.x() - 1.0, 1e-12);
  EXPECT_GT(o.prediction.velocity_mps.y(), 0.9);
}

TEST(V2XObjectFusion, farReportStaysSeparateAndIdsAreStablePerKey)
{
  V2XObjectFusion f{ V2XObjectFusionParams{} };
  const Track t = lidarTrack(1, 0.0, 0.0);
  f.addReports({ report("100:1", 0.0, 3.0, 0.0) });
  std::vector<FusedObject> a = f.fuse(0.1, grid(), { t }, { lidarObject(t) });
  ASSERT_EQ(a.size(), 2u);
  EXPECT_EQ(a[0].source, kSourceLidar);
  EXPECT_EQ(a[1].source, kSourceV2X);
  f.addReports({ report("100:1", 0.2, 3.0, 0.0), report("100:2", 0.2, -3.0, 0.0) });
  std::vector<FusedObject> b = f.fuse(0.3, grid(), { t }, { lidarObject(t) });
  ASSERT_EQ(b.size(), 3u);
  EXPECT_EQ(b[1].id, a[1].id);
  EXPECT_NE(b[2].id, a[1].id);
}

TEST(V2XObjectFusion, oldReportsAreDroppedAndOlderUpdatesIgnored)
{
  V2XObjectFusionParams p;
  p.max_age_s = 1.0;
  V2XObjectFusion f(p);
  EXPECT_EQ(f.addReports({ report("1:1", 5.0, 1.0, 0.0) }), 1u);  // a new key: news
  EXPECT_EQ(f.addReports({ report("1:1", 4.0, 2.0, 0.0) }), 0u);  // older than what is held: ignored
  EXPECT_EQ(f.addReports({ report("1:1", 5.0, 1.0, 0.0) }), 0u);  // the RSU repeating it: no news
  std::vector<FusedObject> out = f.fuse(5.0, grid(), {}, {});
  ASSERT_EQ(out.size(), 1u);
  EXPECT_NEAR(out[0].position_m.x(), 1.0, 1e-12);
  EXPECT_EQ(f.fuse(6.5, grid(), {}, {}).size(), 0u);
  EXPECT_EQ(f.reportCount(), 0u);
}

TEST(V2XObjectFusion, oneToOneAssociationBestFirst)
{
  V2XObjectFusion f{ V2XObjectFusionParams{} };
  const Track a = lidarTrack(1, 0.0, 0.0), b = lidarTrack(2, 0.6, 0.0);
  f.addReports({ report("9:1", 0.0, 0.55, 0.0) });
  const std::vector<FusedObject> out = f.fuse(0.0, grid(), { a, b }, { lidarObject(a), lidarObject(b) });
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[0].source, kSourceLidar);
  EXPECT_EQ(out[1].source, kSourceLidar | kSourceV2X);
}

TEST(V2XObjectFusion, vehicleFootprintIsARotatedRectangleOfItsDimensions)
{
  const GridGeometry g = grid();
  const std::vector<FootprintCell> cells =
      V2XObjectFusion::footprintCells(g, { 0.0, 0.0 }, 4.0, 2.0, M_PI / 2.0, false, 0.5f);
  EXPECT_NEAR(static_cast<double>(cells.size()), 4.0 * 2.0 / (0.05 * 0.05), 200.0);
  double max_x = 0.0, max_y = 0.0;
  for (const FootprintCell& c : cells)
  {
    max_x = std::max(max_x, std::abs(g.centreX(c.x)));
    max_y = std::max(max_y, std::abs(g.centreY(c.y)));
  }
  EXPECT_NEAR(max_x, 1.0, 0.05);  // the width lies along x after the 90 deg turn
  EXPECT_NEAR(max_y, 2.0, 0.05);
  // A tiny object still has its own cell.
  EXPECT_EQ(V2XObjectFusion::footprintCells(g, { 0.01, 0.01 }, 0.001, 0.001, 0.0, true, 1.f).size(), 1u);
}

TEST(V2XObjectFusion, reportedDimensionsReplaceThePriorAxisByAxis)
{
  V2XObjectFusion f{ V2XObjectFusionParams{} };
  V2XObjectInput r = report("1:1", 0.0, 0.0, 0.0);
  r.classification = ObjectClass::kVehicle;
  EXPECT_EQ(f.footprintSize(r), Eigen::Vector2d(4.5, 1.8));
  r.length_m = 5.2;
  EXPECT_EQ(f.footprintSize(r), Eigen::Vector2d(5.2, 1.8));
}

TEST(V2XObjectFusion, covarianceIntersectionIsConsistentAndPicksTheBetterAxis)
{
  // A is precise in x, B in y: CI lies between, never more confident than either in any
  // direction the other does not also support.
  const Eigen::Matrix2d A = Eigen::Vector2d(0.01, 1.0).asDiagonal(), B = Eigen::Vector2d(1.0, 0.01).asDiagonal();
  Eigen::Vector2d m;
  Eigen::Matrix2d P;
  V2XObjectFusion::covarianceIntersection({ 0.0, 0.0 }, A, { 1.0, 1.0 }, B, m, P);
  EXPECT_NEAR(P(0, 0), 0.02, 0.002);
  EXPECT_NEAR(P(1, 1), 0.02, 0.002);
  EXPECT_NEAR(m.x(), 0.0, 0.05);
  EXPECT_NEAR(m.y(), 1.0, 0.05);
  // With equal information it is the same estimate, not twice as certain.
  V2XObjectFusion::covarianceIntersection({ 0.0, 0.0 }, A, { 0.0, 0.0 }, A, m, P);
  EXPECT_NEAR((P - A).norm(), 0.0, 1e-12);
}

TEST(V2XObjectFusion, fusedObjectsPredictLikeTracks)
{
  // A V2X-only pedestrian at 1 m/s in +x: its predicted mass moves 1 m per second.
  const GridGeometry g = grid();
  OccupancyPredictorParams pp;
  pp.horizon_max_s = 2.0;
  OccupancyPredictor predictor(g, pp);
  V2XObjectFusion f{ V2XObjectFusionParams{} };
  f.addReports({ report("1:1", 0.0, 0.0, 0.0, 1.0, 0.0, 0.05) });
  const std::vector<FusedObject> out = f.fuse(0.0, g, {}, {});
  ASSERT_EQ(out.size(), 1u);
  for (double t : { 0.0, 1.0, 2.0 })
  {
    const ObjectLayer layer = predictor.predictObject(out[0].prediction, t);
    const Eigen::Vector2d mean = layer.meanCell();
    EXPECT_NEAR(g.origin_x_m + mean.x() * g.resolution_m, t, 0.03) << t;
    EXPECT_NEAR(g.origin_y_m + mean.y() * g.resolution_m, 0.0, 0.03) << t;
  }
}

TEST(V2XObjectFusion, invalidParamsAreRejected)
{
  V2XObjectFusionParams p;
  p.max_age_s = 0.0;
  EXPECT_THROW(V2XObjectFusion{ p }, std::invalid_argument);
  p = V2XObjectFusionParams{};
  p.footprint_probability = 1.5;
  EXPECT_NE(p.validate().find("footprint_probability"), std::string::npos);
}

TEST(V2XObjectFusion, echoesOfTheOwnStationAreDropped)
{
  V2XObjectFusionParams p;
  p.own_station_id = 1;
  V2XObjectFusion f(p);
  V2XObjectInput echo = report("100:1", 0.0, 1.0, 0.0), mixed = report("100:2", 0.0, 3.0, 0.0),
                 other = report("100:3", 0.0, -3.0, 0.0), bare = report("100:4", 0.0, 0.0, 3.0);
  echo.source_ids = { "1:1000001" };
  mixed.source_ids = { "1:1000002", "2:1000007" };
  other.source_ids = { "11:5" };  // station 11 is not station 1
  EXPECT_TRUE(f.isEcho(echo));
  EXPECT_FALSE(f.isEcho(mixed));
  EXPECT_FALSE(f.isEcho(other));
  EXPECT_FALSE(f.isEcho(bare));
  EXPECT_EQ(f.addReports({ echo, mixed, other, bare }), 3u);  // the echo is no news
  EXPECT_EQ(f.reportCount(), 3u);
}

TEST(V2XObjectFusion, aSecondReportOfATrackedObjectIsAbsorbedNotASecondTrack)
{
  // What two vehicles saw of one pedestrian, not merged by the RSU: both near the lidar track.
  V2XObjectFusion f{ V2XObjectFusionParams{} };
  V2XObjectInput a = report("100:1", 0.0, 1.05, 0.0), b = report("100:2", 0.0, 0.8, 0.1);
  a.source_ids = { "2:5" };
  b.source_ids = { "3:9" };
  f.addReports({ a, b });
  const Track t = lidarTrack(4, 1.0, 0.0);
  const std::vector<FusedObject> out = f.fuse(0.0, grid(), { t }, { lidarObject(t) });
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].source, kSourceLidar | kSourceV2X);
  EXPECT_EQ(out[0].v2x_source_ids, (std::vector<std::string>{ "2:5", "3:9" }));
}
