#include <gtest/gtest.h>

#include <random>

#include "v2x_perception/core/object_tracker.hpp"

using namespace v2x_perception;

namespace
{
DetectedObject det(double x, double y)
{
  DetectedObject d;
  d.centroid_m = Eigen::Vector2d(x, y);
  d.covariance_m2 = 0.01 * Eigen::Matrix2d::Identity();
  d.cells = { { 0, 0, 1.0f } };
  d.mass = 1.0;
  return d;
}

const Track* byId(const ObjectTracker& t, uint32_t id)
{
  for (const Track& tr : t.tracks())
    if (tr.id == id)
      return &tr;
  return nullptr;
}
}  // namespace

TEST(ObjectTracker, birthConfirmCoastDelete)
{
  ObjectTrackerParams p;
  p.confirm_hits = 3;
  p.max_misses = 2;
  ObjectTracker tracker(p);
  tracker.update(0.0, { det(0, 0) });
  ASSERT_EQ(tracker.tracks().size(), 1u);
  const uint32_t id = tracker.tracks()[0].id;
  EXPECT_EQ(tracker.tracks()[0].state, TrackState::kTentative);
  tracker.update(0.2, { det(0.02, 0) });
  EXPECT_EQ(byId(tracker, id)->state, TrackState::kTentative);
  tracker.update(0.4, { det(0.04, 0) });
  EXPECT_EQ(byId(tracker, id)->state, TrackState::kConfirmed);
  EXPECT_EQ(byId(tracker, id)->hits, 3);
  // Misses: coasting, then deleted after max_misses + 1.
  tracker.update(0.6, {});
  ASSERT_NE(byId(tracker, id), nullptr);
  EXPECT_EQ(byId(tracker, id)->state, TrackState::kCoasting);
  tracker.update(0.8, {});
  ASSERT_NE(byId(tracker, id), nullptr);
  tracker.update(1.0, {});
  EXPECT_EQ(byId(tracker, id), nullptr);
}

TEST(ObjectTracker, tentativeTrackDiesOnItsFirstMisses)
{
  ObjectTrackerParams p;
  p.max_tentative_misses = 1;
  ObjectTracker tracker(p);
  tracker.update(0.0, { det(0, 0) });
  tracker.update(0.2, {});
  EXPECT_EQ(tracker.tracks().size(), 1u);
  tracker.update(0.4, {});
  EXPECT_TRUE(tracker.tracks().empty());
}

TEST(ObjectTracker, associatesCrossingNeighboursByMahalanobisDistance)
{
  // Two objects 1 m apart walking in opposite directions along x, seeded noise; ids must stay.
  std::mt19937 rng(7);
  std::normal_distribution<double> n(0.0, 0.02);
  ObjectTracker tracker{ ObjectTrackerParams() };
  for (int k = 0; k <= 50; ++k)
  {
    const double t = 0.2 * k;
    // Detections listed in varying order: association must not depend on it.
    std::vector<DetectedObject> d = { det(0.5 * t + n(rng), 0.0 + n(rng)), det(10.0 - 0.5 * t + n(rng), 1.0 + n(rng)) };
    if (k % 2)
      std::swap(d[0], d[1]);
    tracker.update(t, d);
  }
  ASSERT_EQ(tracker.tracks().size(), 2u);
  for (const Track& t : tracker.tracks())
  {
    EXPECT_EQ(t.state, TrackState::kConfirmed);
    EXPECT_EQ(t.hits, 51);
    const bool lower = t.filter.position().y() < 0.5;
    EXPECT_NEAR(t.filter.velocity().x(), lower ? 0.5 : -0.5, 0.1);
    EXPECT_NEAR(t.filter.velocity().y(), 0.0, 0.1);
  }
  EXPECT_NE(tracker.tracks()[0].id, tracker.tracks()[1].id);
}

TEST(ObjectTracker, farDetectionIsGatedIntoANewTrack)
{
  ObjectTracker tracker{ ObjectTrackerParams() };
  for (int k = 0; k < 5; ++k)
    tracker.update(0.2 * k, { det(0, 0) });
  const uint32_t id = tracker.tracks()[0].id;
  tracker.update(1.0, { det(5.0, 5.0) });
  ASSERT_EQ(tracker.tracks().size(), 2u);
  EXPECT_EQ(byId(tracker, id)->state, TrackState::kCoasting);
  EXPECT_NEAR(byId(tracker, id)->filter.position().norm(), 0.0, 0.05);
}

TEST(ObjectTracker, fastObjectsAreTrackedFromTheirSecondDetection)
{
  // A 4 m/s cyclist and a 12 m/s car, 0.2 s updates, seeded noise: 0.8 m and 2.4 m per update lie
  // outside the gate of a new track's 1 m/s prior; two-point initialisation continues them.
  for (double speed : { 4.0, 12.0 })
  {
    std::mt19937 rng(3);
    std::normal_distribution<double> n(0.0, 0.02);
    ObjectTracker tracker{ ObjectTrackerParams() };
    for (int k = 0; k <= 10; ++k)
      tracker.update(0.2 * k, { det(-5.0 + speed * 0.2 * k + n(rng), 1.0 + n(rng)) });
    ASSERT_EQ(tracker.tracks().size(), 1u) << speed << " m/s";
    const Track& t = tracker.tracks()[0];
    EXPECT_EQ(t.hits, 11) << speed << " m/s";
    EXPECT_EQ(t.state, TrackState::kConfirmed);
    EXPECT_NEAR(t.filter.velocity().x(), speed, 0.2) << speed << " m/s";
    EXPECT_NEAR(t.filter.velocity().y(), 0.0, 0.2);
  }
  // Off: the cyclist's every detection starts a new track.
  ObjectTrackerParams off;
  off.max_init_speed_mps = 0.0;
  ObjectTracker tracker(off);
  for (int k = 0; k <= 4; ++k)
    tracker.update(0.2 * k, { det(-5.0 + 0.8 * k, 1.0) });
  for (const Track& t : tracker.tracks())
    EXPECT_EQ(t.hits, 1);
  // Beyond max_init_speed_mps (20 m/s): no continuation.
  ObjectTracker fast{ ObjectTrackerParams() };
  fast.update(0.0, { det(0.0, 0.0) });
  fast.update(0.2, { det(4.0, 0.0) });
  ASSERT_EQ(fast.tracks().size(), 2u);
  EXPECT_EQ(fast.tracks()[0].hits + fast.tracks()[1].hits, 2);
}

TEST(ObjectTracker, trackWithTooLargeCovarianceIsDeleted)
{
  ObjectTrackerParams p;
  p.max_misses = 1000;
  p.max_position_std_m = 0.5;
  ObjectTracker tracker(p);
  for (int k = 0; k < 4; ++k)
    tracker.update(0.2 * k, { det(0, 0) });
  ASSERT_EQ(tracker.tracks().size(), 1u);
  tracker.update(100.0, {});  // long prediction: covariance explodes
  EXPECT_TRUE(tracker.tracks().empty());
}

TEST(ObjectTracker, stampBackwardsResets)
{
  ObjectTracker tracker{ ObjectTrackerParams() };
  tracker.update(5.0, { det(0, 0) });
  tracker.update(1.0, { det(3, 3) });
  ASSERT_EQ(tracker.tracks().size(), 1u);
  EXPECT_NEAR(tracker.tracks()[0].filter.position().x(), 3.0, 1e-9);
}

TEST(ObjectTracker, validateNamesTheField)
{
  ObjectTrackerParams p;
  p.gate_chi2 = -1.0;
  EXPECT_NE(p.validate().find("gate_chi2"), std::string::npos);
  EXPECT_THROW(ObjectTracker{ p }, std::invalid_argument);
}
