#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <random>

#include <Eigen/Eigenvalues>

#include "v2x_perception/core/occupancy_predictor.hpp"

using namespace v2x_perception;

namespace
{
GridGeometry grid(int size = 200)
{
  GridGeometry g;
  g.resolution_m = 0.05;
  g.width = g.height = size;
  return g;
}

//! Filled disc of radius r cells around cell (cx, cy), probability p.
std::vector<FootprintCell> disc(int cx, int cy, int r, float p)
{
  std::vector<FootprintCell> cells;
  for (int y = -r; y <= r; ++y)
    for (int x = -r; x <= r; ++x)
      if (x * x + y * y <= r * r)
        cells.push_back({ cx + x, cy + y, p });
  return cells;
}

Eigen::Vector2d footprintMean(const std::vector<FootprintCell>& cells)
{
  Eigen::Vector2d s = Eigen::Vector2d::Zero();
  double m = 0;
  for (const auto& c : cells)
  {
    s += c.probability * Eigen::Vector2d(c.x + 0.5, c.y + 0.5);
    m += c.probability;
  }
  return s / m;
}

double footprintMass(const std::vector<FootprintCell>& cells)
{
  double m = 0;
  for (const auto& c : cells)
    m += c.probability;
  return m;
}

OccupancyPredictorParams paper(double heading_rad, double growth_mps = 0.0)
{
  OccupancyPredictorParams p;
  p.mode = PredictionMode::kPaperExact;
  p.paper_speed_mps = 0.1;
  p.paper_heading_rad = heading_rad;
  p.paper_spread_growth_mps = growth_mps;
  return p;
}

int count(const std::vector<int8_t>& layer, int8_t value)
{
  int n = 0;
  for (int8_t v : layer)
    n += v == value;
  return n;
}
}  // namespace

TEST(OccupancyPredictor, paperSpeedShiftsTwoCellsPerSecondInAnyDirection)
{
  // 0.1 m/s at 0.05 m: 2 cells per second, the paper's P = 2V/0.1.
  PredictionObject o;
  o.cells = { { 100, 100, 0.9f }, { 101, 100, 0.5f }, { 100, 101, 0.3f } };
  const Eigen::Vector2d mu0 = footprintMean(o.cells);
  for (double deg : { 0.0, 90.0, 180.0, -90.0, 45.0, -135.0, 30.0, 200.0 })
  {
    const double th = deg * M_PI / 180.0;
    const OccupancyPredictor pred(grid(), paper(th));
    for (double t : { 0.0, 1.0, 2.5, 7.0, 30.0 })
    {
      const ObjectLayer l = pred.predictObject(o, t);
      const Eigen::Vector2d expect = mu0 + 2.0 * t * Eigen::Vector2d(std::cos(th), std::sin(th));
      EXPECT_NEAR(l.meanCell().x(), expect.x(), 1e-4) << deg << " deg, t = " << t;
      EXPECT_NEAR(l.meanCell().y(), expect.y(), 1e-4) << deg << " deg, t = " << t;
    }
  }
}

TEST(OccupancyPredictor, axisAlignedPaperShiftIsCellExact)
{
  PredictionObject o;
  o.cells = { { 50, 60, 0.9f }, { 51, 60, 0.5f } };
  const OccupancyPredictor up(grid(), paper(M_PI / 2));
  const OccupancyPredictor left(grid(), paper(M_PI));
  for (int t = 0; t <= 30; t += 5)
  {
    for (const auto* pr : { &up, &left })
    {
      const ObjectLayer l = pr->predictObject(o, t);
      const int dx = pr == &left ? -2 * t : 0, dy = pr == &up ? 2 * t : 0;
      for (int y = 0; y < l.height; ++y)
        for (int x = 0; x < l.width; ++x)
        {
          const int gx = l.x0 + x - dx, gy = l.y0 + y - dy;
          const float expect = gy == 60 && gx == 50 ? 0.9f : gy == 60 && gx == 51 ? 0.5f : 0.0f;
          EXPECT_NEAR(l.probabilities[y * l.width + x], expect, 1e-5) << "t = " << t;
        }
    }
  }
}

TEST(OccupancyPredictor, massIsConservedPerObject)
{
  OccupancyPredictorParams p;
  const OccupancyPredictor pred(grid(), p);
  PredictionObject o;
  o.cells = disc(80, 90, 4, 0.8f);
  o.velocity_mps = Eigen::Vector2d(0.7, -0.4);
  o.velocity_covariance_m2ps2 << 0.002, 0.0005, 0.0005, 0.001;
  o.offset_m = Eigen::Vector2d(0.013, -0.021);
  const double m0 = footprintMass(o.cells);
  for (double t : pred.horizons())
  {
    const ObjectLayer l = pred.predictObject(o, t);
    EXPECT_NEAR(l.mass(), m0, 1e-4 * m0) << "t = " << t;
    for (float v : l.probabilities)
      EXPECT_LE(v, 1.0f + 1e-6f);
  }
}

TEST(OccupancyPredictor, spreadGrowsCoreShrinksRimWidensByThirtySeconds)
{
  // The paper's Fig. 7: pedestrian at 0.1 m/s in +Y; band 100 core shrinks, band 20 rim grows.
  const OccupancyPredictor pred(grid(), paper(M_PI / 2, 0.005));
  PredictionObject o;
  o.cells = disc(100, 40, 6, 0.95f);
  const std::vector<float> ps(pred.geometry().size(), 0.0f);
  std::vector<std::vector<int8_t>> bands;
  ASSERT_EQ(const_cast<OccupancyPredictor&>(pred).predict(ps, { o }, bands), "");
  ASSERT_EQ(bands.size(), 31u);
  const int core0 = count(bands[0], 100), core30 = count(bands[30], 100);
  const int rim0 = count(bands[0], 20), rim30 = count(bands[30], 20);
  EXPECT_EQ(core0, static_cast<int>(o.cells.size()));
  EXPECT_GT(core30, 0);
  EXPECT_LT(core30, core0);
  EXPECT_EQ(rim0, 0);
  EXPECT_GT(rim30, 0);
  // The spread (covariance of the layer) grows monotonically.
  double last = -1.0;
  for (double t : pred.horizons())
  {
    const double tr = pred.predictObject(o, t).covarianceCells().trace();
    EXPECT_GT(tr, last - 1e-6);
    last = tr;
  }
}

TEST(OccupancyPredictor, trackedSpreadFollowsVelocityCovariance)
{
  OccupancyPredictorParams p;
  p.prediction_acceleration_psd_m2ps3 = 0.0;
  const OccupancyPredictor pred(grid(400), p);
  PredictionObject o;
  o.cells = { { 100, 100, 1.0f } };
  o.velocity_mps = Eigen::Vector2d(0.5, 0.0);
  o.velocity_covariance_m2ps2 << 0.01 * 0.01, 0.0, 0.0, 0.02 * 0.02;
  const double t = 10.0;
  const Eigen::Matrix2d c = pred.predictObject(o, t).covarianceCells();
  // sigma [cells] = sigma_v t / res, plus the discretisation (~1/12 cell^2 and bilinear).
  EXPECT_NEAR(c(0, 0), std::pow(0.01 * t / 0.05, 2), 0.35);
  EXPECT_NEAR(c(1, 1), std::pow(0.02 * t / 0.05, 2), 0.35);
}

TEST(OccupancyPredictor, standingObjectsAreNotMoved)
{
  const OccupancyPredictor pred(grid(), OccupancyPredictorParams());
  PredictionObject slow, uncertain, walking;
  slow.cells = uncertain.cells = walking.cells = disc(100, 100, 3, 0.9f);
  slow.velocity_mps = Eigen::Vector2d(0.02, 0.01);  // below min_speed_mps
  uncertain.velocity_mps = Eigen::Vector2d(0.1, 0.0);
  uncertain.velocity_covariance_m2ps2 = 0.1 * 0.1 * Eigen::Matrix2d::Identity();  // 1 sigma
  walking.velocity_mps = Eigen::Vector2d(0.1, 0.0);
  walking.velocity_covariance_m2ps2 = 0.01 * 0.01 * Eigen::Matrix2d::Identity();
  const Eigen::Vector2d mu0 = footprintMean(slow.cells);
  for (double t : { 5.0, 30.0 })
  {
    EXPECT_LT((pred.predictObject(slow, t).meanCell() - mu0).norm(), 1e-4);
    EXPECT_LT((pred.predictObject(uncertain, t).meanCell() - mu0).norm(), 1e-4);
    EXPECT_NEAR(pred.predictObject(walking, t).meanCell().x() - mu0.x(), 2.0 * t, 1e-3);
  }
}

TEST(OccupancyPredictor, walkingTimeMatchesASimulatedStopAndGoWalker)
{
  // The closed form against 20000 seeded walkers alternating with exponential durations.
  std::mt19937 rng(3);
  const double stop = 0.4, start = 0.5;
  for (bool walking : { true, false })
    for (double t : { 1.0, 5.0, 10.0, 30.0 })
    {
      double sum = 0.0, sum2 = 0.0;
      const int n = 20000;
      for (int i = 0; i < n; ++i)
      {
        bool w = walking;
        double now = 0.0, walked = 0.0;
        while (now < t)
        {
          const double d = std::min(std::exponential_distribution<double>(w ? stop : start)(rng), t - now);
          walked += w ? d : 0.0;
          now += d;
          w = !w;
        }
        sum += walked;
        sum2 += walked * walked;
      }
      const double mean = sum / n, var = sum2 / n - mean * mean;
      const WalkingTime wt = walkingTime(stop, start, walking, t);
      EXPECT_NEAR(wt.mean_s, mean, 0.02 * t) << walking << " " << t;
      EXPECT_NEAR(wt.variance_s2, var, 0.05 * var + 1e-3) << walking << " " << t;
    }
  // No events: all of t walking, or none.
  EXPECT_DOUBLE_EQ(walkingTime(0.0, 0.0, true, 5.0).mean_s, 5.0);
  EXPECT_DOUBLE_EQ(walkingTime(0.0, 0.0, false, 5.0).mean_s, 0.0);
}

TEST(OccupancyPredictor, aStopAndGoWalkerIsShiftedByItsWalkingTimeAndSpreadAlongItsPath)
{
  OccupancyPredictorParams p;
  p.prediction_acceleration_psd_m2ps3 = 0.0;
  const OccupancyPredictor pred(grid(800), p);
  PredictionObject cv, sg, halted;
  cv.cells = sg.cells = halted.cells = disc(100, 400, 3, 0.9f);
  cv.velocity_mps = sg.velocity_mps = Eigen::Vector2d(1.0, 0.0);
  cv.velocity_covariance_m2ps2 = sg.velocity_covariance_m2ps2 = 0.01 * 0.01 * Eigen::Matrix2d::Identity();
  sg.stop_rate_hz = halted.stop_rate_hz = 0.4;
  sg.start_rate_hz = halted.start_rate_hz = 0.5;
  sg.walk_velocity_mps = halted.walk_velocity_mps = Eigen::Vector2d(1.0, 0.0);
  halted.walking_now = false;  // (its own velocity: zero)
  const Eigen::Vector2d mu0 = footprintMean(cv.cells);
  for (double t : { 1.0, 5.0 })
  {
    const WalkingTime w = walkingTime(0.4, 0.5, true, t), wh = walkingTime(0.4, 0.5, false, t);
    EXPECT_NEAR(pred.predictObject(cv, t).meanCell().x() - mu0.x(), t / 0.05, 0.05);
    EXPECT_NEAR(pred.predictObject(sg, t).meanCell().x() - mu0.x(), w.mean_s / 0.05, 0.05);
    EXPECT_NEAR(pred.predictObject(halted, t).meanCell().x() - mu0.x(), wh.mean_s / 0.05, 0.05);
    EXPECT_GT(wh.mean_s, 0.0);
    // Along the path by the walking time's spread (1 m/s), across it as the constant velocity's.
    const Eigen::Matrix2d c = pred.predictObject(sg, t).covarianceCells(), c0 = pred.predictObject(cv, t).covarianceCells();
    EXPECT_NEAR(c(0, 0) - c0(0, 0), w.variance_s2 / (0.05 * 0.05) - std::pow(0.01 / 0.05, 2) * (t * t - w.mean_s * w.mean_s),
                0.05 * c(0, 0));
    EXPECT_LT(c(1, 1), c0(1, 1) + 0.01);
    // A mixture, not one wide Gaussian: the walker who has not stopped by t is where the constant
    // velocity puts it, with the weight e^(-stop rate t) of that hypothesis, everywhere.
    const ObjectLayer a = pred.predictObject(sg, t), b = pred.predictObject(cv, t);
    const double q = std::exp(-0.4 * t);
    for (int y = 0; y < b.height; ++y)
      for (int x = 0; x < b.width; ++x)
      {
        const int ax = b.x0 + x - a.x0, ay = b.y0 + y - a.y0;
        const float pb = b.probabilities[static_cast<size_t>(y) * b.width + x];
        if (pb < 1e-6f)
          continue;
        ASSERT_TRUE(ax >= 0 && ay >= 0 && ax < a.width && ay < a.height);
        EXPECT_GE(a.probabilities[static_cast<size_t>(ay) * a.width + ax], q * pb - 1e-5) << x << "," << y;
      }
  }
}

TEST(OccupancyPredictor, combinesByProbabilisticOrWithStaticLayer)
{
  OccupancyPredictorParams p;
  p.horizon_max_s = 0.0;
  OccupancyPredictor pred(grid(20), p);
  const GridGeometry& g = pred.geometry();
  std::vector<float> ps(g.size(), 0.0f);
  ps[g.linear(0, 0)] = std::numeric_limits<float>::quiet_NaN();
  ps[g.linear(1, 0)] = std::numeric_limits<float>::quiet_NaN();
  ps[g.linear(5, 5)] = 0.3f;  // band 40; with an object of 0.5: 1 - 0.7 * 0.5 = 0.65 -> 70
  PredictionObject a, b, c, d;
  a.cells = { { 10, 10, 0.5f } };
  b.cells = { { 10, 10, 0.5f } };  // OR: 0.75 -> band 100 (a plain sum clipped would also be 100,
  c.cells = { { 5, 5, 0.5f } };    // but max would give 70)
  d.cells = { { 1, 0, 0.3f } };    // on unknown static: the object alone
  std::vector<std::vector<int8_t>> bands;
  ASSERT_EQ(pred.predict(ps, { a, b, c, d }, bands), "");
  ASSERT_EQ(bands.size(), 1u);
  EXPECT_EQ(bands[0][g.linear(10, 10)], 100);
  EXPECT_EQ(bands[0][g.linear(5, 5)], 70);
  EXPECT_EQ(bands[0][g.linear(0, 0)], -1);
  EXPECT_EQ(bands[0][g.linear(1, 0)], 40);
  EXPECT_EQ(bands[0][g.linear(15, 15)], 0);
  // A second call with other objects: nothing of the first one is left over.
  ASSERT_EQ(pred.predict(ps, { d }, bands), "");
  EXPECT_EQ(bands[0][g.linear(10, 10)], 0);
  EXPECT_EQ(bands[0][g.linear(5, 5)], 40);
}

TEST(OccupancyPredictor, noOccupancyPredictedIntoWallsItsMassGoesElsewhere)
{
  // A pedestrian walking at 0.2 m/s towards a wall (a column of static band-100 cells) 10 cells
  // ahead: on the wall the prediction adds nothing (its band is the static one), and the mass that
  // would lie there raises the free cells instead; narrow (splat) and wide (Gaussian) spreads.
  auto centre = [](int8_t band) {
    switch (band)
    {
      case 20: return 0.15;
      case 40: return 0.3;
      case 70: return 0.575;
      case 100: return 0.875;
      default: return 0.0;
    }
  };
  for (const double speed_std : { 0.005, 0.05 })
  {
    std::vector<std::vector<int8_t>> bands[2];
    GridGeometry g;
    for (const double block : { 0.0, 0.75 })
    {
      OccupancyPredictorParams p;
      p.horizon_max_s = 5.0;
      p.blocked_static_probability = block;
      OccupancyPredictor pred(grid(100), p);
      g = pred.geometry();
      std::vector<float> ps(g.size(), 0.0f);
      for (int y = 0; y < 100; ++y)
        ps[g.linear(60, y)] = 1.0f;
      PredictionObject o;
      o.cells = disc(50, 50, 5, 0.7f);  // (band 70, near 100: a few % more shows)
      o.velocity_mps = Eigen::Vector2d(0.2, 0.0);
      o.velocity_covariance_m2ps2 = speed_std * speed_std * Eigen::Matrix2d::Identity();
      ASSERT_EQ(pred.predict(ps, { o }, bands[block > 0.0]), "");
    }
    const auto& off = bands[0];
    const auto& on = bands[1];
    for (size_t k = 0; k < on.size(); ++k)
    {
      double free_on = 0.0, free_off = 0.0;
      for (int y = 0; y < 100; ++y)
        for (int x = 0; x < 100; ++x)
        {
          const size_t i = g.linear(x, y);
          if (x == 60)
          {
            EXPECT_EQ(on[k][i], 100);
            continue;
          }
          free_on += centre(on[k][i]);
          free_off += centre(off[k][i]);
        }
      SCOPED_TRACE(::testing::Message() << "speed std " << speed_std << ", t = " << k << " s");
      if (k == 0)  // not yet at the wall: the same prediction
      {
        EXPECT_EQ(on[k], off[k]);
      }
      else if (k == 2 || k == 3)  // on the wall (the disc spans 11 cells): more on the free cells
      {
        EXPECT_GT(free_on, free_off + 1.0);
      }
    }
  }
  OccupancyPredictorParams bad;
  bad.blocked_static_probability = 1.5;
  EXPECT_NE(bad.validate().find("blocked_static_probability"), std::string::npos);
}

TEST(OccupancyPredictor, objectsLeavingTheGridAreClippedNotCrashing)
{
  OccupancyPredictor pred(grid(40), paper(M_PI, 0.01));
  PredictionObject o;
  o.cells = disc(3, 20, 3, 1.0f);
  std::vector<std::vector<int8_t>> bands;
  ASSERT_EQ(pred.predict(std::vector<float>(pred.geometry().size(), 0.0f), { o }, bands), "");
  EXPECT_GT(count(bands[0], 100), 0);
  EXPECT_EQ(count(bands[30], 100) + count(bands[30], 70) + count(bands[30], 40) + count(bands[30], 20), 0);
  EXPECT_NE(pred.predict(std::vector<float>(7, 0.0f), { o }, bands), "");
  EXPECT_TRUE(bands.empty());
}

TEST(OccupancyPredictor, validateNamesTheField)
{
  OccupancyPredictorParams p;
  p.horizon_step_s = 0.0;
  EXPECT_NE(p.validate().find("horizon_step_s"), std::string::npos);
  EXPECT_THROW(OccupancyPredictor(grid(), p), std::invalid_argument);
  p = OccupancyPredictorParams();
  EXPECT_EQ(p.horizons().size(), 31u);
  EXPECT_DOUBLE_EQ(p.horizons().back(), 30.0);
}

// --- full covariance (issue 6) ---------------------------------------------------------------------

namespace
{
Eigen::Matrix2d rotated(double deg, double along, double across)
{
  const double th = deg * M_PI / 180.0;
  const Eigen::Vector2d a(std::cos(th), std::sin(th)), b(-std::sin(th), std::cos(th));
  return along * along * a * a.transpose() + across * across * b * b.transpose();
}

//! Angle [deg, in (-90, 90]] of the major axis of a 2x2 covariance.
double majorAxisDeg(const Eigen::Matrix2d& c)
{
  return 0.5 * std::atan2(2.0 * c(0, 1), c(0, 0) - c(1, 1)) * 180.0 / M_PI;
}

//! Relative Frobenius distance.
double relDiff(const Eigen::Matrix2d& a, const Eigen::Matrix2d& b) { return (a - b).norm() / b.norm(); }
}  // namespace

TEST(OccupancyPredictor, spreadCovarianceIsTheTracksFullCovarianceAtT)
{
  OccupancyPredictorParams p;
  p.prediction_acceleration_psd_m2ps3 = 2e-4;
  const OccupancyPredictor pred(grid(), p);
  PredictionObject o;
  o.position_covariance_m2 << 4e-4, 1e-4, 1e-4, 2e-4;
  o.position_velocity_covariance_m2ps << 1e-4, 2e-5, 5e-5, 1e-4;  // cov(p_i, v_j), not symmetric
  o.velocity_covariance_m2ps2 = rotated(30.0, 0.05, 0.01);
  for (double t : { 0.0, 1.0, 7.5, 30.0 })
  {
    const Eigen::Matrix2d expect = (o.position_covariance_m2 +
                                    t * (o.position_velocity_covariance_m2ps + o.position_velocity_covariance_m2ps.transpose()) +
                                    t * t * o.velocity_covariance_m2ps2 + 2e-4 * t * t * t / 3.0 * Eigen::Matrix2d::Identity()) /
                                   (0.05 * 0.05);
    EXPECT_LT((pred.spreadCovarianceCells(o, t) - expect).norm(), 1e-9 * expect.norm()) << "t = " << t;
  }
  // Paper mode keeps its isotropic growth whatever the track says.
  const OccupancyPredictor paper_pred(grid(), paper(M_PI / 2, 0.005));
  EXPECT_LT((paper_pred.spreadCovarianceCells(o, 10.0) - Eigen::Matrix2d::Identity()).norm(), 1e-12);
}

TEST(OccupancyPredictor, rotatedCovarianceGivesAFootprintElongatedAlongIt)
{
  // An object moving diagonally whose speed is less certain than its heading: the prediction is
  // elongated along the motion (30 deg, 5:1 in standard deviation), its second moments those of
  // the covariance (plus the footprint's own), its mean where it should be (sub-cell).
  OccupancyPredictorParams p;
  p.kernel_radius_sigmas = 5.0;  // truncation at 3 sigma would shrink the variance by 2-3 %
  const OccupancyPredictor pred(grid(400), p);
  for (const bool point : { true, false })
  {
    PredictionObject o;
    o.cells = point ? std::vector<FootprintCell>{ { 150, 140, 1.0f } } : disc(150, 140, 3, 0.875f);
    o.velocity_mps = 0.3 * Eigen::Vector2d(std::cos(M_PI / 6), std::sin(M_PI / 6));
    o.velocity_covariance_m2ps2 = rotated(30.0, 0.05, 0.01);
    o.position_covariance_m2 = 0.02 * 0.02 * Eigen::Matrix2d::Identity();
    o.position_velocity_covariance_m2ps = 1e-5 * Eigen::Matrix2d::Identity();
    Eigen::Matrix2d footprint = Eigen::Matrix2d::Zero();
    const Eigen::Vector2d mu0 = footprintMean(o.cells);
    for (const auto& c : o.cells)
    {
      const Eigen::Vector2d d = Eigen::Vector2d(c.x + 0.5, c.y + 0.5) - mu0;
      footprint += c.probability * d * d.transpose();
    }
    footprint = footprint / footprintMass(o.cells) + Eigen::Matrix2d::Identity() / 12.0;
    for (double t : { 4.0, 10.0, 20.0 })
    {
      const ObjectLayer l = pred.predictObject(o, t);
      const Eigen::Matrix2d spread = pred.spreadCovarianceCells(o, t);
      const Eigen::Matrix2d c = l.covarianceCells();
      // bilinear splat (narrow regime) adds up to 1/4 cell^2 per axis: allowed by the tolerance
      EXPECT_LT(relDiff(c, spread + footprint), 0.02) << (point ? "point" : "disc") << ", t = " << t << "\n" << c
                                                       << "\nexpected\n" << spread + footprint;
      EXPECT_NEAR(majorAxisDeg(c), 30.0, 1.0) << "t = " << t;
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(c);
      EXPECT_GT(eig.eigenvalues()(1) / eig.eigenvalues()(0), 4.0) << "t = " << t;  // elongated
      const Eigen::Vector2d expect = mu0 + o.velocity_mps * t / 0.05;
      EXPECT_LT((l.meanCell() - expect).norm(), 1e-3) << "t = " << t;
      EXPECT_NEAR(l.mass(), footprintMass(o.cells), 1e-4 * footprintMass(o.cells)) << "t = " << t;
    }
  }
}

TEST(OccupancyPredictor, fullCovarianceConservesMassAndShiftsSubCellExactly)
{
  OccupancyPredictorParams p;
  const OccupancyPredictor pred(grid(400), p);
  for (double deg : { 0.0, 17.0, 45.0, 100.0, -60.0 })
  {
    PredictionObject o;
    o.cells = disc(200, 200, 4, 0.8f);
    o.cells.push_back({ 205, 200, 0.3f });  // a lopsided footprint
    const double th = deg * M_PI / 180.0;
    o.velocity_mps = 0.45 * Eigen::Vector2d(std::cos(th), std::sin(th));
    o.velocity_covariance_m2ps2 = rotated(deg + 10.0, 0.04, 0.015);
    o.position_covariance_m2 = rotated(deg - 30.0, 0.03, 0.01);
    o.position_velocity_covariance_m2ps = 0.5 * rotated(deg, 0.02, 0.01);
    o.offset_m = Eigen::Vector2d(0.013, -0.021);
    const double m0 = footprintMass(o.cells);
    const Eigen::Vector2d mu0 = footprintMean(o.cells);
    for (double t : pred.horizons())
    {
      const ObjectLayer l = pred.predictObject(o, t);
      EXPECT_NEAR(l.mass(), m0, 1e-4 * m0) << deg << " deg, t = " << t;
      const Eigen::Vector2d expect = mu0 + (o.offset_m + o.velocity_mps * t) / 0.05;
      EXPECT_LT((l.meanCell() - expect).norm(), 2e-3) << deg << " deg, t = " << t;
      for (float v : l.probabilities)
        EXPECT_LE(v, 1.0f + 1e-6f);
    }
  }
}

// --- the fast banded path against a straightforward reference ----------------------------------------

namespace reference
{
// The model written out plainly: double precision, std::exp per cell, brute-force sums, the tilt
// found by Newton's method on the explicit weights (the predictor uses cumulant polynomials, float
// recurrences along rows, only the cells above min_cell_probability, and SIMD bands).

double roundSym(double x) { return x < 0.0 ? -std::floor(-x + 0.5) : std::floor(x + 0.5); }

//! Weights of cells -U..U around the cell nearest a centre at offset phi, normalised, mean phi.
std::vector<double> window(double sigma, double radius_sigmas, double phi)
{
  if (!(sigma >= 1e-3))
    return { 1.0 };
  const int u_max = static_cast<int>(std::ceil(radius_sigmas * sigma + 0.5));
  const double beta = 0.5 / (sigma * sigma);
  std::vector<double> w(2 * u_max + 1);
  auto weights = [&](double lambda) {
    double top = -1e300;
    for (int u = -u_max; u <= u_max; ++u)
      top = std::max(top, -beta * u * u + lambda * u);
    double sum = 0.0;
    for (int u = -u_max; u <= u_max; ++u)
      sum += (w[u + u_max] = std::exp(-beta * u * u + lambda * u - top));
    for (double& v : w)
      v /= sum;
  };
  double lambda = 2.0 * beta * phi;
  weights(lambda);
  if (sigma >= 0.8)  // mean corrected to phi exactly
    for (int it = 0; it < 50; ++it)
    {
      double m = 0.0, v = 0.0;
      for (int u = -u_max; u <= u_max; ++u)
        m += u * w[u + u_max];
      for (int u = -u_max; u <= u_max; ++u)
        v += (u - m) * (u - m) * w[u + u_max];
      if (std::abs(m - phi) < 1e-13)
        break;
      lambda += (phi - m) / v;
      weights(lambda);
    }
  return w;
}

using Layer = std::map<std::pair<int, int>, double>;  // (x, y) -> p

//! Gaussian of `mass` at (cx, cy) [cell index units], sheared factorisation, windows as above.
void gaussian(double mass, double cx, double cy, const Eigen::Matrix2d& cov, double r, Layer& out)
{
  const double sxx = cov(0, 0) + 1e-9, syy = cov(1, 1) + 1e-9, sxy = cov(0, 1);
  const int row0 = static_cast<int>(roundSym(cy));
  const std::vector<double> wy = window(std::sqrt(syy), r, cy - row0);
  const int uy = static_cast<int>(wy.size() / 2);
  const double shear = sxy / syy, sc = std::sqrt(std::max(sxx - sxy * shear, 1e-9));
  for (int v = -uy; v <= uy; ++v)
  {
    const int y = row0 + v;
    const double xc = cx + shear * (y - cy);
    const int n0 = static_cast<int>(roundSym(xc));
    const std::vector<double> wx = window(sc, r, xc - n0);
    const int ux = static_cast<int>(wx.size() / 2);
    for (int u = -ux; u <= ux; ++u)
      out[{ n0 + u, y }] += mass * wy[v + uy] * wx[u + ux];
  }
}

bool psd(const Eigen::Matrix2d& m) { return m(0, 0) >= 0 && m(1, 1) >= 0 && m.determinant() >= 0; }

//! One object at t: narrow (splat (x) centred kernel) or moment-matched wide Gaussian.
Layer predictObject(const OccupancyPredictor& pred, const PredictionObject& o, double t)
{
  const double res = pred.geometry().resolution_m, r = pred.params().kernel_radius_sigmas;
  const Eigen::Matrix2d cov = pred.spreadCovarianceCells(o, t);
  const Eigen::Vector2d shift = (o.offset_m + pred.effectiveVelocity(o) * t) / res;
  const double m = footprintMass(o.cells);
  const Eigen::Vector2d mu = footprintMean(o.cells);
  Eigen::Matrix2d fc = Eigen::Matrix2d::Zero();
  for (const auto& c : o.cells)
  {
    const Eigen::Vector2d d = Eigen::Vector2d(c.x + 0.5, c.y + 0.5) - mu;
    fc += c.probability * d * d.transpose();
  }
  fc = fc / m + Eigen::Matrix2d::Identity() / 12.0;
  const Eigen::Matrix2d total = cov + fc;
  Layer out;
  // (moment-matched also when five times the footprint's width in one direction)
  const bool elongated = Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(cov).eigenvalues().maxCoeff() >=
                         25.0 * Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(fc).eigenvalues().maxCoeff();
  if ((psd(cov - 4.0 * fc) || elongated) && total(1, 1) >= 0.64 &&
      total(0, 0) - total(0, 1) * total(0, 1) / total(1, 1) >= 0.64)
  {
    gaussian(m, mu.x() + shift.x() - 0.5, mu.y() + shift.y() - 0.5, total, r, out);
    return out;
  }
  Layer kernel;
  gaussian(1.0, 0.0, 0.0, cov, r, kernel);
  const int ix = static_cast<int>(std::floor(shift.x())), iy = static_cast<int>(std::floor(shift.y()));
  const double ax = shift.x() - ix, ay = shift.y() - iy;
  Layer splat;
  for (const auto& c : o.cells)
  {
    splat[{ c.x + ix, c.y + iy }] += c.probability * (1 - ax) * (1 - ay);
    splat[{ c.x + ix + 1, c.y + iy }] += c.probability * ax * (1 - ay);
    splat[{ c.x + ix, c.y + iy + 1 }] += c.probability * (1 - ax) * ay;
    splat[{ c.x + ix + 1, c.y + iy + 1 }] += c.probability * ax * ay;
  }
  for (const auto& s : splat)
    for (const auto& k : kernel)
      out[{ s.first.first + k.first.first, s.first.second + k.first.second }] += s.second * k.second;
  return out;
}
}  // namespace reference

TEST(OccupancyPredictor, fastPathMatchesAStraightforwardReference)
{
  GridGeometry g = grid();
  g.width = 160;
  g.height = 120;
  // Footprints: a disc, a lopsided cluster of band values next to it (the two overlap at some
  // horizons), a standing object (separable narrow path), one leaving the grid.
  std::vector<PredictionObject> objects(4);
  objects[0].cells = disc(40, 50, 3, 0.875f);
  objects[0].velocity_mps = Eigen::Vector2d(0.4, 0.3);
  objects[0].velocity_covariance_m2ps2 = rotated(37.0, 0.04, 0.012);
  objects[0].position_covariance_m2 = rotated(-20.0, 0.03, 0.015);
  objects[0].position_velocity_covariance_m2ps = 0.3 * rotated(37.0, 0.03, 0.01);
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 6; ++x)
      objects[1].cells.push_back({ 52 + x, 44 + y + x / 3, (x + y) % 3 ? 0.875f : 0.575f });
  objects[1].velocity_mps = Eigen::Vector2d(-0.25, 0.15);
  objects[1].velocity_covariance_m2ps2 = rotated(-50.0, 0.03, 0.02);
  objects[1].offset_m = Eigen::Vector2d(0.012, -0.007);
  objects[2].cells = disc(120, 90, 2, 0.875f);
  objects[2].velocity_mps = Eigen::Vector2d(0.01, 0.0);  // standing
  objects[2].velocity_covariance_m2ps2 = 0.01 * 0.01 * Eigen::Matrix2d::Identity();
  objects[3].cells = disc(150, 20, 3, 0.575f);
  objects[3].velocity_mps = Eigen::Vector2d(0.5, -0.1);
  objects[3].velocity_covariance_m2ps2 = rotated(10.0, 0.02, 0.01);
  std::vector<float> ps(g.size(), 0.02f);
  for (int x = 0; x < g.width; ++x)
    ps[g.linear(x, 100)] = 0.95f;  // a wall
  for (int y = 0; y < 60; ++y)
    for (int x = 0; x < 30; ++x)
      ps[g.linear(x, y)] = std::numeric_limits<float>::quiet_NaN();  // never seen
  for (int y = 60; y < 70; ++y)
    for (int x = 0; x < g.width; ++x)
      ps[g.linear(x, y)] = 0.3f;  // band 40 under the objects

  for (const bool paper_mode : { false, true })
  {
    OccupancyPredictorParams p = paper_mode ? paper(0.5, 0.005) : OccupancyPredictorParams();
    p.blocked_static_probability = 0.0;  // the combination alone (the redistribution: its own test)
    OccupancyPredictor pred(g, p);
    std::vector<std::vector<int8_t>> bands;
    ASSERT_EQ(pred.predict(ps, objects, bands), "");
    ASSERT_EQ(bands.size(), pred.horizons().size());
    const ProbabilityBands b;
    const float min_p = static_cast<float>(p.min_cell_probability);
    int compared = 0, mismatched = 0, at_an_edge = 0;
    for (size_t k = 0; k < pred.horizons().size(); ++k)
    {
      const double t = pred.horizons()[k];
      std::vector<double> nd(g.size(), 1.0);
      std::vector<bool> touched(g.size(), false), ambiguous(g.size(), false);
      for (const PredictionObject& o : objects)
      {
        const reference::Layer l = reference::predictObject(pred, o, t);
        // the exact per-object layer of the predictor agrees cell by cell
        const ObjectLayer fast = pred.predictObject(o, t);
        double worst = 0.0, peak = 0.0;
        for (const auto& c : l)
        {
          const int fx = c.first.first - fast.x0, fy = c.first.second - fast.y0;
          const double f = fx >= 0 && fy >= 0 && fx < fast.width && fy < fast.height ?
                               fast.probabilities[static_cast<size_t>(fy) * fast.width + fx] :
                               0.0;
          worst = std::max(worst, std::abs(f - c.second));
          peak = std::max(peak, c.second);
        }
        EXPECT_LT(worst, 2e-5 * peak + 1e-9) << (paper_mode ? "paper" : "tracked") << ", t = " << t;
        for (const auto& c : l)
        {
          const int x = c.first.first, y = c.first.second;
          if (x < 0 || y < 0 || x >= g.width || y >= g.height)
            continue;
          const size_t i = g.linear(x, y);
          if (std::abs(c.second - min_p) < 1e-4 * min_p + 1e-7)
            ambiguous[i] = true;
          if (c.second >= min_p)
          {
            nd[i] *= 1.0 - std::min(c.second, 1.0);
            touched[i] = true;
          }
        }
      }
      for (size_t i = 0; i < g.size(); ++i)
      {
        int8_t expect = b.quantize(ps[i]);
        double total = ps[i];
        if (touched[i])
        {
          total = std::isnan(ps[i]) ? 1.0 - nd[i] : 1.0 - (1.0 - ps[i]) * nd[i];
          expect = std::isnan(ps[i]) && total < ProbabilityBands::kLowerEdge ? ProbabilityBands::kUnknown :
                                                                               b.quantize(static_cast<float>(total));
        }
        ++compared;
        if (bands[k][i] == expect)
          continue;
        bool edge = ambiguous[i];
        for (float e : { ProbabilityBands::kLowerEdge, ProbabilityBands::kMediumEdge, ProbabilityBands::kHighEdge,
                         ProbabilityBands::kCertainEdge })
          edge = edge || std::abs(total - e) < 1e-4;
        if (edge)
          ++at_an_edge;
        else
          ++mismatched;
        EXPECT_TRUE(edge) << (paper_mode ? "paper" : "tracked") << ", t = " << t << ", cell " << i % g.width << ", "
                          << i / g.width << ": " << int(bands[k][i]) << " vs " << int(expect) << " (total " << total
                          << ")";
      }
    }
    EXPECT_EQ(mismatched, 0);
    EXPECT_LE(at_an_edge, compared / 100000 + 5);
    // the objects did overlap (OR path) and were not all off the grid
    int changed = 0;
    for (const auto& layer : bands)
      for (size_t i = 0; i < g.size(); ++i)
        changed += layer[i] != b.quantize(ps[i]);
    EXPECT_GT(changed, 1000);
  }
}
