#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

#include "v2x_perception/core/occupancy_prediction_pipeline.hpp"
#include "v2x_perception/core/probability_bands.hpp"
#include "v2x_perception/core/track_prediction.hpp"

using namespace v2x_perception;

namespace
{
GridGeometry grid()
{
  GridGeometry g;
  g.width = g.height = 160;  // 8 m x 8 m at 0.05 m
  return g;
}

/*! A dynamic grid (bands) with a pedestrian-sized disc of band 100 at (x, y); the rest free. */
std::vector<int8_t> walkerGrid(const GridGeometry& g, double x, double y)
{
  std::vector<int8_t> bands(g.size(), 0);
  for (int r = 0; r < g.height; ++r)
    for (int c = 0; c < g.width; ++c)
    {
      const double dx = (c + 0.5) * g.resolution_m - x, dy = (r + 0.5) * g.resolution_m - y;
      if (dx * dx + dy * dy <= 0.2 * 0.2)
        bands[static_cast<size_t>(r) * g.width + c] = 100;
    }
  return bands;
}

/*! The walker of the tests: from (1, 4) along +x at 1 m/s. */
double walkerX(double t_s)
{
  return 1.0 + t_s;
}

size_t occupiedCells(const std::vector<int8_t>& layer)
{
  size_t n = 0;
  for (const int8_t v : layer)
    n += v > 0;
  return n;
}

/*! Mean column of the cells of band >= 20. */
double meanColumn(const GridGeometry& g, const std::vector<int8_t>& layer)
{
  double sum = 0.0;
  size_t n = 0;
  for (size_t i = 0; i < layer.size(); ++i)
    if (layer[i] >= 20)
    {
      sum += static_cast<double>(i % g.width);
      ++n;
    }
  return n ? sum / n : std::numeric_limits<double>::quiet_NaN();
}

V2XObjectInput pedestrianReport(double t_s, double x, double y)
{
  V2XObjectInput r;
  r.key = "7:1";
  r.classification = ObjectClass::kPedestrian;
  r.measurement_time_s = t_s;
  r.position_m = Eigen::Vector2d(x, y);
  r.position_covariance_m2 = 0.01 * Eigen::Matrix2d::Identity();
  r.velocity_covariance_m2ps2 = 0.01 * Eigen::Matrix2d::Identity();
  return r;
}
}  // namespace

TEST(OccupancyPredictionPipeline, aWalkerIsTrackedAndPredictedAlongItsPath)
{
  const GridGeometry g = grid();
  OccupancyPredictionPipeline pipeline{ OccupancyPredictionPipelineParams() };
  const std::vector<float> unknown_static(g.size(), std::numeric_limits<float>::quiet_NaN());
  size_t skipped = 0;
  for (int k = 0; k <= 30; ++k)  // 3 s of grids at 10 Hz; updates every 0.2 s
  {
    const double t = 0.1 * k;
    if (!pipeline.updateFromGrid(t, g, walkerGrid(g, walkerX(t), 4.0), nullptr))
      ++skipped;
  }
  EXPECT_EQ(skipped, 15u);  // every other grid: update_period_s 0.2
  ASSERT_TRUE(pipeline.hasUpdate());
  const auto& u = pipeline.last();
  EXPECT_TRUE(u.from_grid);
  EXPECT_DOUBLE_EQ(u.stamp_s, 3.0);
  ASSERT_EQ(u.lidar_tracks.size(), 1u);
  ASSERT_EQ(u.fused.size(), 1u);
  EXPECT_NEAR(u.lidar_tracks[0].filter.velocity().x(), 1.0, 0.1);
  EXPECT_TRUE(u.moving[0]);

  std::vector<std::vector<int8_t>> bands;
  ASSERT_EQ(pipeline.predict(unknown_static, bands), "");
  const std::vector<double> h = pipeline.horizons();
  ASSERT_EQ(bands.size(), h.size());
  // The footprint's centre moves 1 m per second of horizon, 20 cells at 0.05 m.
  const double c0 = meanColumn(g, bands[0]);
  EXPECT_NEAR(c0, walkerX(3.0) / g.resolution_m, 2.0);
  for (size_t k = 1; k < h.size() && h[k] <= 3.0; ++k)
    EXPECT_NEAR(meanColumn(g, bands[k]) - c0, h[k] / g.resolution_m, 3.0 + 2.0 * h[k]) << "horizon " << h[k];
}

TEST(OccupancyPredictionPipeline, givesTheOutputOfItsPartsChainedByHand)
{
  const GridGeometry g = grid();
  const OccupancyPredictionPipelineParams p;
  OccupancyPredictionPipeline pipeline(p);
  const ObjectExtractor extractor(p.extractor);
  ObjectTracker tracker(p.tracker);
  V2XObjectFusion fusion(p.fusion);
  OccupancyPredictor predictor(g, p.predictor);
  const Eigen::Vector2d sensor(0.5, 0.5);
  std::vector<float> static_p(g.size(), 0.0f);
  for (size_t i = 0; i < g.size(); i += 97)
    static_p[i] = 0.875f;  // some static structure
  std::vector<std::vector<int8_t>> by_pipeline, by_hand;
  for (int k = 0; k <= 10; ++k)
  {
    const double t = 0.2 * k;
    const std::vector<int8_t> bands = walkerGrid(g, walkerX(t), 4.0);
    ASSERT_TRUE(pipeline.updateFromGrid(t, g, bands, &sensor));
    std::vector<float> dynamic_p(bands.size());
    for (size_t i = 0; i < bands.size(); ++i)
      dynamic_p[i] = ProbabilityBands::centre(bands[i]);
    tracker.update(t, extractor.extract(g, dynamic_p, &sensor));
    const std::vector<FusedObject> fused =
        fusion.fuse(t, g, tracker.tracks(), predictionObjectsOf(tracker.tracks(), tracker, predictor));
    std::vector<PredictionObject> objects;
    for (const FusedObject& f : fused)
      if (f.state != TrackState::kTentative)
        objects.push_back(f.prediction);
    ASSERT_EQ(pipeline.predict(static_p, by_pipeline), "");
    ASSERT_EQ(predictor.predict(static_p, objects, by_hand), "");
    ASSERT_EQ(by_pipeline, by_hand) << "at " << t << " s";
    ASSERT_EQ(pipeline.last().fused.size(), fused.size());
  }
  EXPECT_GT(occupiedCells(by_hand.back()), 0u);
}

TEST(OccupancyPredictionPipeline, pipelinesThatStartOnDifferentGridsUpdateAtTheSameStamps)
{
  // Grids every 0.1 s, updates every 0.2 s: one pipeline sees the first grid, the other starts a
  // grid later (its nodelet subscribed late); from then on both use the same grids.
  const GridGeometry g = grid();
  OccupancyPredictionPipeline early{ OccupancyPredictionPipelineParams() }, late{ OccupancyPredictionPipelineParams() };
  std::vector<double> early_stamps, late_stamps;
  for (int k = 0; k <= 40; ++k)
  {
    const double t = 100.0 + 0.1 * k;
    const std::vector<int8_t> bands = walkerGrid(g, walkerX(0.1 * k), 4.0);
    if (early.updateFromGrid(t, g, bands, nullptr))
      early_stamps.push_back(t);
    if (k >= 1 && late.updateFromGrid(t, g, bands, nullptr))
      late_stamps.push_back(t);
  }
  ASSERT_GE(late_stamps.size(), 19u);
  EXPECT_EQ(std::vector<double>(early_stamps.end() - 19, early_stamps.end()),
            std::vector<double>(late_stamps.end() - 19, late_stamps.end()));
  for (size_t i = 1; i < early_stamps.size(); ++i)
    EXPECT_NEAR(early_stamps[i] - early_stamps[i - 1], 0.2, 1e-9);  // regular: one per period
}

TEST(OccupancyPredictionPipeline, aGridOlderThanTheLastUpdateResetsTheTracks)
{
  const GridGeometry g = grid();
  OccupancyPredictionPipeline pipeline{ OccupancyPredictionPipelineParams() };
  for (int k = 0; k <= 10; ++k)
    pipeline.updateFromGrid(10.0 + 0.2 * k, g, walkerGrid(g, walkerX(0.2 * k), 4.0), nullptr);
  ASSERT_EQ(pipeline.last().lidar_tracks.size(), 1u);
  const uint32_t id = pipeline.last().lidar_tracks[0].id;
  EXPECT_GE(pipeline.last().lidar_tracks[0].hits, 5);
  EXPECT_TRUE(pipeline.timeWentBack(1.0));
  EXPECT_TRUE(pipeline.due(1.0));
  ASSERT_TRUE(pipeline.updateFromGrid(1.0, g, walkerGrid(g, walkerX(0.0), 4.0), nullptr));  // a replayed bag
  ASSERT_EQ(pipeline.last().lidar_tracks.size(), 1u);
  EXPECT_EQ(pipeline.last().lidar_tracks[0].hits, 1);  // a new track
  EXPECT_NE(pipeline.last().lidar_tracks[0].id, id);
}

TEST(OccupancyPredictionPipeline, v2xNewsGiveAnUpdateAtTheirStampWithTheTracksMovedThere)
{
  const GridGeometry g = grid();
  OccupancyPredictionPipeline pipeline{ OccupancyPredictionPipelineParams() };
  EXPECT_FALSE(pipeline.updateFromV2X({ pedestrianReport(0.0, 6.0, 1.0) }, 0.0, true));  // no grid yet
  for (int k = 0; k <= 10; ++k)
    pipeline.updateFromGrid(0.2 * k, g, walkerGrid(g, walkerX(0.2 * k), 4.0), nullptr);
  const Eigen::Vector2d at_grid = pipeline.last().lidar_tracks[0].filter.position();

  // A report of another pedestrian (far from the walker) at 2.1 s.
  ASSERT_TRUE(pipeline.updateFromV2X({ pedestrianReport(2.1, 6.0, 1.0) }, 2.1, true));
  const auto& u = pipeline.last();
  EXPECT_FALSE(u.from_grid);
  EXPECT_DOUBLE_EQ(u.stamp_s, 2.1);
  ASSERT_EQ(u.lidar_tracks.size(), 1u);
  EXPECT_NEAR(u.lidar_tracks[0].filter.position().x() - at_grid.x(), 0.1, 0.03);  // 0.1 s at 1 m/s
  ASSERT_EQ(u.fused.size(), 2u);
  std::vector<int8_t> v2x_layer;
  ASSERT_EQ(pipeline.predictV2XLayer(v2x_layer), "");
  ASSERT_EQ(v2x_layer.size(), g.size());
  // Only the V2X object, centred on its cell (6 m -> column 120, row 20).
  EXPECT_GT(v2x_layer[20 * g.width + 120], 0);
  EXPECT_EQ(v2x_layer[80 * g.width + static_cast<int>(at_grid.x() / g.resolution_m)], 0);

  // The same report again is no news; a list stamped before the last output comes 1 us after it.
  EXPECT_FALSE(pipeline.updateFromV2X({ pedestrianReport(2.1, 6.0, 1.0) }, 2.1, true));
  ASSERT_TRUE(pipeline.updateFromV2X({ pedestrianReport(2.12, 6.0, 1.0) }, 2.05, true));
  EXPECT_NEAR(pipeline.last().stamp_s, 2.1 + 1e-6, 1e-9);
  // Without `update` the report is held for the next grid, with no update of its own.
  EXPECT_FALSE(pipeline.updateFromV2X({ pedestrianReport(2.15, 6.0, 1.1) }, 2.15, false));
  ASSERT_TRUE(pipeline.updateFromGrid(2.2, g, walkerGrid(g, walkerX(2.2), 4.0), nullptr));
  EXPECT_EQ(pipeline.last().fused.size(), 2u);
}

TEST(OccupancyPredictionPipeline, invalidParametersAreRefusedAndTheOldOnesKept)
{
  OccupancyPredictionPipelineParams p;
  p.update_period_s = -1.0;
  EXPECT_THROW(OccupancyPredictionPipeline{ p }, std::invalid_argument);

  OccupancyPredictionPipeline pipeline{ OccupancyPredictionPipelineParams() };
  const GridGeometry g = grid();
  for (int k = 0; k <= 5; ++k)
    pipeline.updateFromGrid(0.2 * k, g, walkerGrid(g, walkerX(0.2 * k), 4.0), nullptr);
  OccupancyPredictionPipelineParams bad;
  bad.predictor.horizon_step_s = 0.0;
  EXPECT_THROW(pipeline.setParams(bad), std::invalid_argument);
  EXPECT_DOUBLE_EQ(pipeline.params().predictor.horizon_step_s, OccupancyPredictorParams().horizon_step_s);

  // A valid change keeps the tracks and applies from the next update.
  OccupancyPredictionPipelineParams slower;
  slower.update_period_s = 1.0;
  const uint32_t id = pipeline.last().lidar_tracks.at(0).id;
  pipeline.setParams(slower);
  EXPECT_FALSE(pipeline.due(1.2));
  EXPECT_TRUE(pipeline.due(2.0));
  ASSERT_TRUE(pipeline.updateFromGrid(2.0, g, walkerGrid(g, walkerX(2.0), 4.0), nullptr));
  ASSERT_EQ(pipeline.last().lidar_tracks.size(), 1u);
  EXPECT_EQ(pipeline.last().lidar_tracks[0].id, id);
  EXPECT_THROW(pipeline.updateFromGrid(3.0, g, std::vector<int8_t>(10, 0), nullptr), std::invalid_argument);
}
