#include <gtest/gtest.h>

#include <cmath>

#include "v2x_perception/core/track_prediction.hpp"

using namespace v2x_perception;

namespace
{
DetectedObject det(double x, double y)
{
  DetectedObject d;
  d.centroid_m = Eigen::Vector2d(x, y);
  d.covariance_m2 = 0.0004 * Eigen::Matrix2d::Identity();
  const int cx = static_cast<int>(std::lround(x / 0.05)), cy = static_cast<int>(std::lround(y / 0.05));
  for (int k = -2; k <= 2; ++k)
    d.cells.push_back({ cx + k, cy, 1.0f });
  d.footprint = d.cells;
  d.mass = 5;
  return d;
}

GridGeometry grid()
{
  GridGeometry g;
  g.width = g.height = 200;
  return g;
}
}  // namespace

TEST(TrackPrediction, aSteadyWalkerIsPredictedWithItsSteadyVelocity)
{
  ObjectTracker tracker{ ObjectTrackerParams() };
  const OccupancyPredictor predictor(grid(), OccupancyPredictorParams());
  for (int k = 0; k <= 50; ++k)  // 10 s at 0.5 m/s along +x, detections every 0.2 s
    tracker.update(0.2 * k, { det(1.0 + 0.1 * k, 2.0) });
  ASSERT_EQ(tracker.tracks().size(), 1u);
  const Track& t = tracker.tracks()[0];
  const PredictionObject o = predictionObjectOf(t, tracker, predictor);
  const SteadyVelocity steady = tracker.steadyVelocity(t);
  ASSERT_TRUE(tracker.agrees(t, steady));
  EXPECT_EQ(o.velocity_mps, steady.velocity_mps);  // the line, not the filter's estimate
  EXPECT_NEAR(o.velocity_mps.x(), 0.5, 0.01);
  EXPECT_TRUE(o.position_velocity_covariance_m2ps.isZero());
  EXPECT_EQ(o.position_covariance_m2, t.filter.positionCovariance());
  EXPECT_EQ(o.cells.size(), t.last_detection.footprint.size());
  EXPECT_EQ(o.offset_m, t.filter.position() - t.last_detection.centroid_m);
  EXPECT_DOUBLE_EQ(o.stop_rate_hz, 0.0);  // never seen to stop
  EXPECT_EQ(predictionObjectsOf(tracker.tracks(), tracker, predictor).size(), 1u);
}

TEST(TrackPrediction, aYoungTrackTakesTheFiltersVelocityAndCrossCovariance)
{
  ObjectTracker tracker{ ObjectTrackerParams() };
  const OccupancyPredictor predictor(grid(), OccupancyPredictorParams());
  for (int k = 0; k <= 3; ++k)
    tracker.update(0.2 * k, { det(1.0 + 0.1 * k, 2.0) });
  ASSERT_EQ(tracker.tracks().size(), 1u);
  const Track& t = tracker.tracks()[0];
  ASSERT_FALSE(tracker.agrees(t, tracker.steadyVelocity(t)));  // under steady_window_min_s
  const PredictionObject o = predictionObjectOf(t, tracker, predictor);
  EXPECT_EQ(o.velocity_mps, t.filter.velocity());
  EXPECT_EQ(o.velocity_covariance_m2ps2, t.filter.velocityCovariance());
  EXPECT_EQ(o.position_velocity_covariance_m2ps, (t.filter.covariance().topRightCorner<2, 2>()).eval());
}
