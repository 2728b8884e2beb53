#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <set>

#include "v2x_perception/core/object_tracker.hpp"

using namespace v2x_perception;

namespace
{
/*! A detection at (x, y) of `n` cells in a row (0.05 m cells about the origin), footprint = cells. */
DetectedObject det(double x, double y, int n = 3)
{
  DetectedObject d;
  d.centroid_m = Eigen::Vector2d(x, y);
  d.covariance_m2 = 0.01 * Eigen::Matrix2d::Identity();
  const int cx = static_cast<int>(std::lround(x / 0.05)), cy = static_cast<int>(std::lround(y / 0.05));
  for (int k = 0; k < n; ++k)
    d.cells.push_back({ cx - n / 2 + k, cy, 1.0f });
  d.footprint = d.cells;
  d.mass = n;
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
  tracker.update(0.6, { det(0.06, 0) });  // confirmed for two updates: may coast max_misses
  // Misses: coasting, then deleted after max_misses + 1.
  tracker.update(0.8, {});
  ASSERT_NE(byId(tracker, id), nullptr);
  EXPECT_EQ(byId(tracker, id)->state, TrackState::kCoasting);
  tracker.update(1.0, {});
  ASSERT_NE(byId(tracker, id), nullptr);
  tracker.update(1.2, {});
  EXPECT_EQ(byId(tracker, id), nullptr);
}

TEST(ObjectTracker, aYoungTrackCoastsOnlyAsLongAsItWasConfirmed)
{
  // A fragment's track must not outlive the fragment: confirmed one update ago, gone after one
  // miss, while a track confirmed for longer coasts.
  ObjectTracker tracker{ ObjectTrackerParams() };
  for (int k = 0; k < 3; ++k)
    tracker.update(0.2 * k, { det(0, 0), det(3.0, 0) });
  for (int k = 3; k < 10; ++k)
    tracker.update(0.2 * k, { det(0, 0) });
  const Track* old_track = tracker.tracks().empty() ? nullptr : &tracker.tracks()[0];
  ASSERT_NE(old_track, nullptr);
  const uint32_t old_id = old_track->id;
  for (int k = 10; k < 13; ++k)
    tracker.update(0.2 * k, { det(3.0, 0) });  // a new object, confirmed at k = 12
  ASSERT_EQ(tracker.tracks().size(), 2u);
  tracker.update(2.6, {});
  tracker.update(2.8, {});
  ASSERT_EQ(tracker.tracks().size(), 1u);
  EXPECT_EQ(tracker.tracks()[0].id, old_id);
}

TEST(ObjectTracker, oneObjectOneTrack)
{
  ObjectTracker tracker{ ObjectTrackerParams() };
  for (int k = 0; k < 5; ++k)
    tracker.update(0.2 * k, { det(0, 0) });
  ASSERT_EQ(tracker.tracks().size(), 1u);
  // A fragment two cells from the object's footprint and a two-cell remnant 1 m away start no
  // track; a detection 1 m away does.
  tracker.update(1.0, { det(0, 0), det(0.0, 0.15), det(1.0, 1.0, 2) });
  EXPECT_EQ(tracker.tracks().size(), 1u);
  tracker.update(1.2, { det(0, 0), det(1.0, 0.0) });
  EXPECT_EQ(tracker.tracks().size(), 2u);
  // Off: the fragment is an object of its own.
  ObjectTrackerParams off;
  off.fragment_gap_cells = -1;
  off.min_birth_cells = 1;
  ObjectTracker all(off);
  for (int k = 0; k < 5; ++k)
    all.update(0.2 * k, { det(0, 0) });
  all.update(1.0, { det(0, 0), det(0.0, 0.15), det(1.0, 1.0, 2) });
  EXPECT_EQ(all.tracks().size(), 3u);
}

TEST(ObjectTracker, aCoastingTrackNextToOneSeenNowIsDeleted)
{
  // Two confirmed tracks 0.4 m apart (a walker and a fragment of it the grid showed for a while):
  // when only one is seen, the other goes at once; one 1.5 m away coasts.
  ObjectTracker tracker{ ObjectTrackerParams() };
  for (int k = 0; k < 8; ++k)
    tracker.update(0.2 * k, { det(0, 0), det(0.4, 0), det(1.5, 0) });
  ASSERT_EQ(tracker.tracks().size(), 3u);
  tracker.update(1.6, { det(0, 0) });
  ASSERT_EQ(tracker.tracks().size(), 2u);
  for (const Track& t : tracker.tracks())
    EXPECT_TRUE(std::abs(t.filter.position().x()) < 0.1 || std::abs(t.filter.position().x() - 1.5) < 0.1)
        << t.filter.position().transpose();
}

TEST(ObjectTracker, aPedestrianWhoStopsKeepsItsTrack)
{
  // 1.2 m/s in +y for 3 s, then standing: the constant-velocity gate loses it, reacquisition keeps
  // the same track and its velocity drops to the standstill at once; seeded noise.
  std::mt19937 rng(5);
  std::normal_distribution<double> n(0.0, 0.02);
  ObjectTracker tracker{ ObjectTrackerParams() };
  uint32_t id = 0;
  for (int k = 0; k <= 30; ++k)
  {
    const double t = 0.2 * k, y = 1.2 * std::min(t, 3.0);
    tracker.update(t, { det(n(rng), y + n(rng)) });
    if (k == 10)
    {
      ASSERT_EQ(tracker.tracks().size(), 1u);
      id = tracker.tracks()[0].id;
    }
    if (k >= 10)
    {
      ASSERT_EQ(tracker.tracks().size(), 1u) << t << " s";  // (no tentative one either)
      EXPECT_EQ(tracker.tracks()[0].id, id) << t << " s";
    }
  }
  EXPECT_LT(tracker.tracks()[0].filter.velocity().norm(), 0.2);
  // Off: the standing pedestrian becomes a second track while the first coasts on.
  ObjectTrackerParams off;
  off.reacquire_distance_m = 0.0;
  ObjectTracker lost(off);
  bool two = false;
  for (int k = 0; k <= 20; ++k)
  {
    const double t = 0.2 * k;
    lost.update(t, { det(0.0, 1.2 * std::min(t, 3.0)) });
    two = two || lost.tracks().size() == 2u;
  }
  EXPECT_TRUE(two);
}

TEST(ObjectTracker, aStandingPedestrianWhoStartsKeepsItsTrack)
{
  // 1.2 m/s in -y for 2 s, standing for 2 s, then 1.2 m/s in +y at once, unseen for the first
  // 0.2 s of the walk (its cells are not dynamic yet): the standing track's gate has no room for
  // it, reacquisition keeps the same track and takes the walking speed at once; seeded noise.
  std::mt19937 rng(7);
  std::normal_distribution<double> n(0.0, 0.01);
  auto run = [&](const ObjectTrackerParams& params, size_t& confirmed_tracks, double& speed_after_start) {
    ObjectTracker tracker(params);
    std::set<uint32_t> confirmed;
    for (int k = 0; k <= 30; ++k)
    {
      const double t = 0.2 * k, y = t < 2.0 ? -1.2 * (2.0 - t) : 1.2 * std::max(0.0, t - 4.0);
      if (k == 21)
      {
        tracker.update(t, {});
        continue;
      }
      tracker.update(t, { det(n(rng), y + n(rng)) });
      for (const Track& tr : tracker.tracks())
        if (tr.state != TrackState::kTentative)
          confirmed.insert(tr.id);
      if (k == 22)
        speed_after_start = tracker.tracks().empty() ? 0.0 : tracker.tracks()[0].filter.speed();
    }
    confirmed_tracks = confirmed.size();
  };
  size_t confirmed_ids = 0;
  double speed = 0.0;
  run(ObjectTrackerParams(), confirmed_ids, speed);
  EXPECT_EQ(confirmed_ids, 1u);
  EXPECT_NEAR(speed, 1.2, 0.25);    // the walking speed, not a Kalman filter's lag
  // Without the acceleration reach the standing track misses the start and a second one is born.
  ObjectTrackerParams off;
  off.max_reacquire_acceleration_mps2 = 0.5;
  run(off, confirmed_ids, speed);
  EXPECT_GT(confirmed_ids, 1u);
}

TEST(ObjectTracker, aStopAndGoWalkerGetsItsRates)
{
  // 2.5 s walking at 1.2 m/s, 2 s standing, three times; seeded noise. The stops and restarts
  // are counted, and the rates approach 1 / 2.5 s and 1 / 2 s (with the prior's seconds, and one
  // restart, added).
  std::mt19937 rng(9);
  std::normal_distribution<double> n(0.0, 0.01);
  ObjectTracker tracker{ ObjectTrackerParams() };
  double y = 0.0;
  bool checked_standing = false;
  for (int k = 0; k <= 68; ++k)
  {
    const double t = 0.2 * k, phase = std::fmod(t, 4.5);
    if (k > 0 && phase > 1e-9 && phase <= 2.5 + 1e-9)
      y += 0.24;
    tracker.update(t, { det(n(rng), y + n(rng)) });
    ASSERT_EQ(tracker.tracks().size(), 1u) << t << " s";
    const Track& tr = tracker.tracks()[0];
    if (std::abs(t - 3.8) < 1e-9)  // standing since 2.5 s
    {
      EXPECT_TRUE(tr.standing);
      EXPECT_EQ(tr.stops, 1);
      const StopAndGoRates r = tracker.stopAndGoRates(tr);
      ASSERT_TRUE(r.valid);
      EXPECT_NEAR(r.start_rate_hz, 1.0 / (1.3 + 2.0), 0.05) << "no restart yet: the prior's one";
      EXPECT_NEAR(tr.walk_velocity_mps.y(), 1.2, 0.3);
      checked_standing = true;
    }
  }
  EXPECT_TRUE(checked_standing);
  const Track& tr = tracker.tracks()[0];
  EXPECT_EQ(tr.stops, 3);
  EXPECT_EQ(tr.restarts, 2);
  const StopAndGoRates r = tracker.stopAndGoRates(tr);
  ASSERT_TRUE(r.valid);
  EXPECT_NEAR(r.stop_rate_hz, 3.0 / (7.5 + 2.0), 0.06);
  EXPECT_NEAR(r.start_rate_hz, (2.0 + 1.0) / (3 * 2.0 + 2.0), 0.06);
}

TEST(ObjectTracker, aWalkerWhoStartsSlowlyAfterAStopIsWalkingAgain)
{
  // 1.2 m/s for 2 s, standing for 2 s, then accelerating at 0.05 m/s^2 to 0.5 m/s (the gate
  // follows it): walking again, and the record counts the restart.
  ObjectTracker tracker{ ObjectTrackerParams() };
  double y = 0.0, v = 0.0;
  for (int k = 0; k <= 80; ++k)
  {
    const double t = 0.2 * k;
    if (t <= 2.0 + 1e-9)
      y = 1.2 * t;
    else if (t > 4.0 + 1e-9)
    {
      v = std::min(0.5, v + 0.05 * 0.2);
      y += v * 0.2;
    }
    tracker.update(t, { det(0.0, y) });
    ASSERT_EQ(tracker.tracks().size(), 1u) << t << " s";
    if (std::abs(t - 3.8) < 1e-9)
    {
      EXPECT_TRUE(tracker.tracks()[0].standing);
    }
  }
  const Track& tr = tracker.tracks()[0];
  EXPECT_EQ(tr.stops, 1);
  EXPECT_EQ(tr.restarts, 1);
  EXPECT_FALSE(tr.standing);
  EXPECT_GT(tr.walked_since_event_s, 1.0);
}

TEST(ObjectTracker, steadyVelocityFromTheLongestLine)
{
  // 0.1 m/s in +y with 2 cm noise (seeded): after 10 s the line's velocity is far better than the
  // filter's, its reported std covers the error, and it shrinks with the window.
  std::mt19937 rng(11);
  std::normal_distribution<double> n(0.0, 0.02);
  ObjectTracker tracker{ ObjectTrackerParams() };
  double std_at_2s = 0.0;
  for (int k = 0; k <= 60; ++k)
  {
    const double t = 0.2 * k;
    tracker.update(t, { det(n(rng), 0.1 * t + n(rng)) });
    const SteadyVelocity s = tracker.steadyVelocity(tracker.tracks()[0]);
    if (k == 3)
    {
      EXPECT_FALSE(s.valid) << "0.6 s of history";
    }
    if (k == 10)
    {
      ASSERT_TRUE(s.valid);
      std_at_2s = std::sqrt(s.covariance_m2ps2(1, 1));
    }
  }
  const Track& t = tracker.tracks()[0];
  const SteadyVelocity s = tracker.steadyVelocity(t);
  ASSERT_TRUE(s.valid);
  EXPECT_NEAR(s.window_s, 10.0, 0.21);
  const double err = (s.velocity_mps - Eigen::Vector2d(0.0, 0.1)).norm();
  EXPECT_LT(err, 0.006);
  EXPECT_LT(err, 3.0 * std::sqrt(s.covariance_m2ps2.trace()));
  EXPECT_LT(std::sqrt(s.covariance_m2ps2(1, 1)), 0.5 * std_at_2s);
  EXPECT_LT(std::sqrt(s.covariance_m2ps2(1, 1)), 0.5 * std::sqrt(t.filter.velocityCovariance()(1, 1)));
  EXPECT_TRUE(tracker.agrees(t, s));
  SteadyVelocity off = s;
  off.velocity_mps.x() += 0.5;  // a line the filter contradicts
  EXPECT_FALSE(tracker.agrees(t, off));
  // A turn 1.6 s ago: the long windows bend (at their end); a short one holds.
  for (int k = 61; k <= 68; ++k)
  {
    const double time = 0.2 * k;
    tracker.update(time, { det(0.1 * (time - 12.0) + n(rng), 1.2 + n(rng)) });
  }
  const SteadyVelocity turned = tracker.steadyVelocity(tracker.tracks()[0]);
  ASSERT_TRUE(turned.valid);
  EXPECT_LE(turned.window_s, 2.5);  // windows of 10, 5, 2.5 s: the first after the turn
  EXPECT_NEAR(turned.velocity_mps.x(), 0.1, 0.05);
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
  ObjectTrackerParams q;
  q.min_birth_cells = 0;
  EXPECT_NE(q.validate().find("min_birth_cells"), std::string::npos);
  EXPECT_THROW(ObjectTracker{ p }, std::invalid_argument);
}
