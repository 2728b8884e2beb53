#include "v2x_perception/ros_interface/occupancy_prediction_ros.hpp"

// STL
#include <cmath>
#include <limits>
#include <stdexcept>

// ROS
#include <visualization_msgs/MarkerArray.h>

// v2x_perception
#include "v2x_perception/PredictedOccupancy.h"
#include "v2x_perception/TrackedObjectArray.h"
#include "v2x_perception/core/probability_bands.hpp"
#include "v2x_perception/ros_interface/conversions.hpp"

namespace v2x_perception
{
namespace
{

ObjectExtractorParams extractorParams(const ros::NodeHandle& pnh)
{
  ObjectExtractorParams p;
  p.seed_probability = pnh.param("seed_probability", p.seed_probability);
  p.min_cells = pnh.param("min_cells", p.min_cells);
  p.connectivity = pnh.param("connectivity", p.connectivity);
  p.max_gap_cells = pnh.param("max_gap_cells", p.max_gap_cells);
  return p;
}

ObjectTrackerParams trackerParams(const ros::NodeHandle& pnh)
{
  ObjectTrackerParams p;
  p.white_acceleration_psd_m2ps3 = pnh.param("white_acceleration_psd_m2ps3", p.white_acceleration_psd_m2ps3);
  p.initial_velocity_std_mps = pnh.param("initial_velocity_std_mps", p.initial_velocity_std_mps);
  p.measurement_std_m = pnh.param("measurement_std_m", p.measurement_std_m);
  p.footprint_covariance_weight = pnh.param("footprint_covariance_weight", p.footprint_covariance_weight);
  p.gate_chi2 = pnh.param("gate_chi2", p.gate_chi2);
  p.confirm_hits = pnh.param("confirm_hits", p.confirm_hits);
  p.max_misses = pnh.param("max_misses", p.max_misses);
  p.max_tentative_misses = pnh.param("max_tentative_misses", p.max_tentative_misses);
  p.max_position_std_m = pnh.param("max_position_std_m", p.max_position_std_m);
  return p;
}

OccupancyPredictorParams predictorParams(const ros::NodeHandle& pnh)
{
  OccupancyPredictorParams p;
  p.horizon_max_s = pnh.param("horizon_max_s", p.horizon_max_s);
  p.horizon_step_s = pnh.param("horizon_step_s", p.horizon_step_s);
  const std::string mode = pnh.param<std::string>("mode", "tracked");
  if (mode == "tracked")
    p.mode = PredictionMode::kTracked;
  else if (mode == "paper_exact")
    p.mode = PredictionMode::kPaperExact;
  else
    throw std::invalid_argument("occupancy_prediction: mode must be 'tracked' or 'paper_exact', not '" + mode + "'");
  p.prediction_acceleration_psd_m2ps3 =
      pnh.param("prediction_acceleration_psd_m2ps3", p.prediction_acceleration_psd_m2ps3);
  p.min_speed_mps = pnh.param("min_speed_mps", p.min_speed_mps);
  p.standing_speed_sigmas = pnh.param("standing_speed_sigmas", p.standing_speed_sigmas);
  p.paper_speed_mps = pnh.param("paper_speed_mps", p.paper_speed_mps);
  p.paper_heading_rad = pnh.param("paper_heading_deg", p.paper_heading_rad * 180.0 / M_PI) * M_PI / 180.0;
  p.paper_spread_growth_mps = pnh.param("paper_spread_growth_mps", p.paper_spread_growth_mps);
  p.kernel_radius_sigmas = pnh.param("kernel_radius_sigmas", p.kernel_radius_sigmas);
  p.min_cell_probability = pnh.param("min_cell_probability", p.min_cell_probability);
  p.free_as_unknown = pnh.param("free_as_unknown", p.free_as_unknown);
  const std::string err = p.validate();
  if (!err.empty())
    throw std::invalid_argument("occupancy_prediction: " + err);
  return p;
}

bool sameGeometry(const GridGeometry& a, const GridGeometry& b)
{
  return a.width == b.width && a.height == b.height && a.resolution_m == b.resolution_m &&
         a.origin_x_m == b.origin_x_m && a.origin_y_m == b.origin_y_m;
}
}  // namespace

float OccupancyPredictionRos::bandProbability(int8_t value)
{
  switch (value)
  {
    case ProbabilityBands::kFree:
      return 0.0f;
    case ProbabilityBands::kLow:
      return 0.5f * (ProbabilityBands::kLowerEdge + ProbabilityBands::kMediumEdge);
    case ProbabilityBands::kMedium:
      return 0.5f * (ProbabilityBands::kMediumEdge + ProbabilityBands::kHighEdge);
    case ProbabilityBands::kHigh:
      return 0.5f * (ProbabilityBands::kHighEdge + ProbabilityBands::kCertainEdge);
    case ProbabilityBands::kCertain:
      return 0.5f * (ProbabilityBands::kCertainEdge + 1.0f);
    default:
      return std::numeric_limits<float>::quiet_NaN();
  }
}

OccupancyPredictionRos::OccupancyPredictionRos(ros::NodeHandle nh, ros::NodeHandle pnh)
  : extractor_(extractorParams(pnh)), tracker_(trackerParams(pnh)), predictor_params_(predictorParams(pnh))
{
  update_period_s_ = pnh.param("update_period_s", update_period_s_);
  display_horizon_s_ = pnh.param("display_horizon_s", display_horizon_s_);
  if (!(update_period_s_ >= 0.0 && std::isfinite(update_period_s_)))
    throw std::invalid_argument("occupancy_prediction: update_period_s must be >= 0");
  const std::vector<double> h = predictor_params_.horizons();
  for (size_t k = 1; k < h.size(); ++k)
    if (std::abs(h[k] - display_horizon_s_) < std::abs(h[display_index_] - display_horizon_s_))
      display_index_ = k;

  tracks_pub_ = nh.advertise<TrackedObjectArray>("tracked_objects", 5);
  markers_pub_ = nh.advertise<visualization_msgs::MarkerArray>("tracked_objects_markers", 5);
  prediction_pub_ = nh.advertise<PredictedOccupancy>("predicted_occupancy", 2);
  grid_pub_ = nh.advertise<nav_msgs::OccupancyGrid>("predicted_grid", 2);
  // Without the static layer the layers hold the predicted dynamic occupancy alone (evaluation).
  if (pnh.param("use_static_layer", true))
    static_sub_ = nh.subscribe("static_grid", 2, &OccupancyPredictionRos::staticCallback, this);
  dynamic_sub_ = nh.subscribe("dynamic_grid", 10, &OccupancyPredictionRos::dynamicCallback, this);
  ROS_INFO("occupancy_prediction: %zu horizons up to %.1f s (%s), update every %.2f s, display %.1f s", h.size(),
           predictor_params_.horizon_max_s,
           predictor_params_.mode == PredictionMode::kPaperExact ? "paper_exact" : "tracked", update_period_s_,
           h[display_index_]);
}

void OccupancyPredictionRos::staticCallback(const nav_msgs::OccupancyGrid::ConstPtr& msg)
{
  static_grid_ = msg;
}

void OccupancyPredictionRos::dynamicCallback(const nav_msgs::OccupancyGrid::ConstPtr& msg)
{
  GridGeometry g;
  const std::string invalid = fromMapMetaData(*msg, g);
  if (!invalid.empty())
  {
    ROS_ERROR_THROTTLE(5.0, "occupancy_prediction: dynamic_grid rejected: %s", invalid.c_str());
    return;
  }
  const double stamp = msg->header.stamp.toSec();
  if (stamp < last_update_s_)
  {
    ROS_WARN_THROTTLE(5.0, "occupancy_prediction: time went backwards (%.3f -> %.3f s): tracks reset",
                      last_update_s_, stamp);
    tracker_.reset();
    last_update_s_ = -1e300;
  }
  if (stamp - last_update_s_ < update_period_s_ - 1e-6)
    return;
  last_update_s_ = stamp;

  if (!predictor_ || !sameGeometry(predictor_->geometry(), g))
  {
    if (predictor_ && (predictor_->geometry().width != g.width || predictor_->geometry().height != g.height))
      ROS_ERROR_THROTTLE(5.0, "occupancy_prediction: dynamic_grid changed size (%dx%d -> %dx%d); predicting on the new one",
                         predictor_->geometry().width, predictor_->geometry().height, g.width, g.height);
    predictor_ = std::make_unique<OccupancyPredictor>(g, predictor_params_);
  }
  const size_t n = g.size();
  dynamic_p_.resize(n);
  for (size_t i = 0; i < n; ++i)
    dynamic_p_[i] = bandProbability(msg->data[i]);
  static_p_.assign(n, std::numeric_limits<float>::quiet_NaN());
  if (static_grid_)
  {
    GridGeometry sg;
    if (fromMapMetaData(*static_grid_, sg).empty() && sameGeometry(sg, g))
      for (size_t i = 0; i < n; ++i)
        static_p_[i] = bandProbability(static_grid_->data[i]);
    else
      ROS_ERROR_THROTTLE(5.0, "occupancy_prediction: static_grid does not match dynamic_grid; static layer unknown");
  }

  tracker_.update(stamp, extractor_.extract(g, dynamic_p_));
  std::vector<PredictionObject> objects;
  std::vector<bool> moving;
  for (const Track& t : tracker_.tracks())
  {
    PredictionObject o;
    o.velocity_mps = t.filter.velocity();
    o.velocity_covariance_m2ps2 = t.filter.velocityCovariance();
    o.position_covariance_m2 = t.filter.positionCovariance();
    o.position_velocity_covariance_m2ps = t.filter.covariance().topRightCorner<2, 2>();
    moving.push_back(predictor_->effectiveVelocity(o).squaredNorm() > 0.0);
    if (t.state == TrackState::kTentative)
      continue;
    o.cells = t.last_detection.cells;
    o.offset_m = t.filter.position() - t.last_detection.centroid_m;
    objects.push_back(std::move(o));
  }
  publishTracks(msg->header, moving);

  const bool want_prediction = prediction_pub_.getNumSubscribers() > 0;
  const bool want_grid = grid_pub_.getNumSubscribers() > 0;
  if (!want_prediction && !want_grid)
    return;
  const std::string err = predictor_->predict(static_p_, objects, bands_);
  if (!err.empty())
  {
    ROS_ERROR_THROTTLE(5.0, "occupancy_prediction: %s", err.c_str());
    return;
  }
  if (want_grid)
  {
    nav_msgs::OccupancyGrid out;
    out.header = msg->header;
    out.info = msg->info;
    out.data = bands_[display_index_];
    grid_pub_.publish(out);
  }
  if (want_prediction)
  {
    PredictedOccupancy out;
    out.header = msg->header;
    out.info = msg->info;
    out.mode = predictor_params_.mode == PredictionMode::kPaperExact ? PredictedOccupancy::MODE_PAPER_EXACT :
                                                                       PredictedOccupancy::MODE_TRACKED;
    out.data.reserve(n * bands_.size());
    for (size_t k = 0; k < bands_.size(); ++k)
    {
      out.horizons_s.push_back(static_cast<float>(predictor_->horizons()[k]));
      out.data.insert(out.data.end(), bands_[k].begin(), bands_[k].end());
    }
    prediction_pub_.publish(out);
  }
}

void OccupancyPredictionRos::publishTracks(const std_msgs::Header& header, const std::vector<bool>& moving)
{
  const GridGeometry& g = predictor_->geometry();
  TrackedObjectArray arr;
  arr.header = header;
  visualization_msgs::MarkerArray markers;
  visualization_msgs::Marker clear;
  clear.header = header;
  clear.action = visualization_msgs::Marker::DELETEALL;
  markers.markers.push_back(clear);
  const double now = header.stamp.toSec();
  for (size_t i = 0; i < tracker_.tracks().size(); ++i)
  {
    const Track& t = tracker_.tracks()[i];
    const ConstantVelocityFilter& f = t.filter;
    TrackedObject o;
    o.id = t.id;
    o.state = static_cast<uint8_t>(t.state);
    o.age_s = t.ageS(now);
    o.hits = static_cast<uint32_t>(t.hits);
    o.position.x = f.position().x();
    o.position.y = f.position().y();
    o.velocity.x = f.velocity().x();
    o.velocity.y = f.velocity().y();
    for (int r = 0; r < 2; ++r)
      for (int c = 0; c < 2; ++c)
      {
        o.position_covariance[2 * r + c] = f.positionCovariance()(r, c);
        o.velocity_covariance[2 * r + c] = f.velocityCovariance()(r, c);
      }
    o.speed = f.speed();
    o.speed_std = std::sqrt(f.speedVariance());
    o.heading = f.heading();
    o.heading_std = std::sqrt(f.headingVariance());
    o.moving = moving[i];
    for (const FootprintCell& c : t.last_detection.cells)
    {
      geometry_msgs::Point p;
      p.x = g.centreX(c.x);
      p.y = g.centreY(c.y);
      o.footprint_cells.push_back(p);
      o.footprint_probabilities.push_back(c.probability);
    }
    arr.objects.push_back(o);

    if (t.state == TrackState::kTentative)
      continue;
    visualization_msgs::Marker m;
    m.header = header;
    m.ns = "tracked_objects";
    m.id = static_cast<int>(t.id);
    m.type = visualization_msgs::Marker::ARROW;
    m.action = visualization_msgs::Marker::ADD;
    m.pose.orientation.w = 1.0;
    geometry_msgs::Point a = o.position, b = o.position;
    // Arrow: where the object is predicted to be in 1 s (at least 0.1 m long to stay visible).
    const double len = std::max(o.speed, 0.1);
    b.x += len * std::cos(o.heading);
    b.y += len * std::sin(o.heading);
    m.points = { a, b };
    m.scale.x = 0.05;
    m.scale.y = 0.1;
    m.scale.z = 0.1;
    m.color.a = 1.0f;
    m.color.r = moving[i] ? 1.0f : 0.2f;
    m.color.g = moving[i] ? 0.4f : 0.8f;
    m.color.b = 0.1f;
    markers.markers.push_back(m);
    visualization_msgs::Marker text = m;
    text.ns = "tracked_objects_ids";
    text.type = visualization_msgs::Marker::TEXT_VIEW_FACING;
    text.points.clear();
    text.pose.position = a;
    text.pose.position.z = 0.5;
    text.scale.z = 0.2;
    char buf[64];
    std::snprintf(buf, sizeof(buf), "%u: %.2f m/s", t.id, o.speed);
    text.text = buf;
    markers.markers.push_back(text);
  }
  tracks_pub_.publish(arr);
  markers_pub_.publish(markers);
}

}  // namespace v2x_perception
