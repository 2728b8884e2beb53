#include "v2x_perception/core/occupancy_prediction_pipeline.hpp"

// STL
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <utility>

// v2x_perception
#include "v2x_perception/core/probability_bands.hpp"
#include "v2x_perception/core/track_prediction.hpp"

namespace v2x_perception
{
std::string OccupancyPredictionPipelineParams::validate() const
{
  for (const std::string& err : { extractor.validate(), tracker.validate(), predictor.validate(), fusion.validate() })
    if (!err.empty())
      return err;
  if (!(update_period_s >= 0.0 && std::isfinite(update_period_s)))
    return "update_period_s must be >= 0";
  return "";
}

namespace
{
const OccupancyPredictionPipelineParams& validated(const OccupancyPredictionPipelineParams& p)
{
  const std::string err = p.validate();
  if (!err.empty())
    throw std::invalid_argument(err);
  return p;
}
}  // namespace

OccupancyPredictionPipeline::OccupancyPredictionPipeline(const OccupancyPredictionPipelineParams& params)
  : params_(validated(params)), extractor_(params.extractor), tracker_(params.tracker), fusion_(params.fusion)
{
}

OccupancyPredictionPipeline::~OccupancyPredictionPipeline() = default;

void OccupancyPredictionPipeline::setParams(const OccupancyPredictionPipelineParams& params)
{
  validated(params);
  extractor_ = ObjectExtractor(params.extractor);
  tracker_.setParams(params.tracker);
  fusion_.setParams(params.fusion);
  params_ = params;
  if (predictor_)
  {
    const GridGeometry g = predictor_->geometry();  // a copy: buildPredictors replaces its owner
    buildPredictors(g);
  }
}

bool OccupancyPredictionPipeline::due(double stamp_s) const
{
  const double period = params_.update_period_s;
  if (timeWentBack(stamp_s) || period <= 0.0 || !hasUpdate())
    return true;
  // The first grid of each period of grid time (k period <= stamp < (k + 1) period), at least half
  // a period after the last update: two pipelines on the same grids update at the same stamps
  // whichever grid reached each first (the 1e-6 puts a stamp on a multiple into its own period).
  const auto slot = [period](double t) { return std::floor(t / period + 1e-6); };
  return slot(stamp_s) > slot(last_update_s_) && stamp_s - last_update_s_ >= 0.5 * period - 1e-6;
}

bool OccupancyPredictionPipeline::geometryChanges(const GridGeometry& g) const
{
  return !predictor_ || predictor_->geometry() != g;
}

void OccupancyPredictionPipeline::buildPredictors(const GridGeometry& g)
{
  predictor_ = std::make_unique<OccupancyPredictor>(g, params_.predictor);
  OccupancyPredictorParams now_only = params_.predictor;  // the V2X layer: horizon 0 only
  now_only.horizon_max_s = 0.0;
  now_only.mode = PredictionMode::kTracked;
  v2x_layer_predictor_ = std::make_unique<OccupancyPredictor>(g, now_only);
  free_p_.assign(g.size(), 0.0f);
}

void OccupancyPredictionPipeline::reset()
{
  tracker_.reset();
  fusion_.reset();
  last_update_s_ = last_output_s_ = -1e300;
}

bool OccupancyPredictionPipeline::updateFromGrid(double stamp_s, const GridGeometry& g,
                                                 const std::vector<int8_t>& bands, const Eigen::Vector2d* sensor_m)
{
  if (bands.size() != g.size())
    throw std::invalid_argument("OccupancyPredictionPipeline: grid data size does not match its geometry");
  if (timeWentBack(stamp_s))
    reset();
  if (!due(stamp_s))
    return false;
  last_update_s_ = stamp_s;
  if (geometryChanges(g))
    buildPredictors(g);
  dynamic_p_.resize(g.size());
  for (size_t i = 0; i < dynamic_p_.size(); ++i)
    dynamic_p_[i] = ProbabilityBands::centre(bands[i]);
  tracker_.update(stamp_s, extractor_.extract(g, dynamic_p_, sensor_m));
  fuseAt(stamp_s, true, tracker_.tracks());
  return true;
}

bool OccupancyPredictionPipeline::updateFromV2X(const std::vector<V2XObjectInput>& reports, double stamp_s,
                                                bool update)
{
  const size_t news = fusion_.addReports(reports);
  if (!update || news == 0 || !hasUpdate())
    return false;
  const double stamp = std::max(stamp_s, last_output_s_ + 1e-6);
  std::vector<Track> moved = tracker_.tracks();
  const double psd = tracker_.params().white_acceleration_psd_m2ps3;
  for (Track& t : moved)
    t.filter.predict(stamp, psd);
  fuseAt(stamp, false, std::move(moved));
  return true;
}

void OccupancyPredictionPipeline::fuseAt(double stamp_s, bool from_grid, std::vector<Track> lidar_tracks)
{
  last_output_s_ = stamp_s;
  last_.stamp_s = stamp_s;
  last_.from_grid = from_grid;
  last_.lidar_tracks = std::move(lidar_tracks);
  const std::vector<PredictionObject> lidar_objects = predictionObjectsOf(last_.lidar_tracks, tracker_, *predictor_);
  last_.fused = fusion_.fuse(stamp_s, predictor_->geometry(), last_.lidar_tracks, lidar_objects);
  last_.moving.clear();
  for (const FusedObject& f : last_.fused)
    last_.moving.push_back(predictor_->effectiveVelocity(f.prediction).squaredNorm() > 0.0);
}

std::string OccupancyPredictionPipeline::predict(const std::vector<float>& static_probabilities,
                                                 std::vector<std::vector<int8_t>>& bands)
{
  if (!predictor_)
    return "no grid yet";
  std::vector<PredictionObject> objects;
  for (const FusedObject& f : last_.fused)
    if (f.state != TrackState::kTentative)
      objects.push_back(f.prediction);
  return predictor_->predict(static_probabilities, objects, bands);
}

std::string OccupancyPredictionPipeline::predictV2XLayer(std::vector<int8_t>& bands)
{
  if (!v2x_layer_predictor_)
    return "no grid yet";
  std::vector<PredictionObject> v2x_only;
  for (const FusedObject& f : last_.fused)
    if (f.state != TrackState::kTentative && f.source == kSourceV2X)
      v2x_only.push_back(f.prediction);
  const std::string err = v2x_layer_predictor_->predict(free_p_, v2x_only, v2x_layers_);
  if (err.empty())
    bands = v2x_layers_[0];
  return err;
}

}  // namespace v2x_perception
