#include <gtest/gtest.h>

#include <cmath>
#include <limits>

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
