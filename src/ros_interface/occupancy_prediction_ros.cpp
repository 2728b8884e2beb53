#include "v2x_perception/ros_interface/occupancy_prediction_ros.hpp"

// STL
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

// ROS
#include <tf2/LinearMath/Matrix3x3.h>
#include <tf2/LinearMath/Quaternion.h>
#include <visualization_msgs/MarkerArray.h>

// v2x_perception
#include "v2x_perception/PredictedOccupancy.h"
#include "v2x_perception/TrackedObjectArray.h"
#include "v2x_perception/core/grid_resampling.hpp"
#include "v2x_perception/core/probability_bands.hpp"
#include "v2x_perception/ros_interface/conversions.hpp"
#include "v2x_perception/ros_interface/grid_params.hpp"
#include "v2x_perception/ros_interface/tf_lookup.hpp"

namespace v2x_perception
{
namespace
{

ObjectExtractorParams extractorParams(const ros::NodeHandle& pnh)
{
  ObjectExtractorParams p;
  p.seed_probability = declared(pnh, "seed_probability", p.seed_probability);
  p.min_cells = declared(pnh, "min_cells", p.min_cells);
  p.connectivity = declared(pnh, "connectivity", p.connectivity);
  p.max_gap_cells = declared(pnh, "max_gap_cells", p.max_gap_cells);
  p.object_radius_m = declared(pnh, "object_radius_m", p.object_radius_m);
  p.max_fit_extent = declared(pnh, "max_fit_extent", p.max_fit_extent);
  p.min_fit_cells = declared(pnh, "min_fit_cells", p.min_fit_cells);
  p.max_fit_rms_m = declared(pnh, "max_fit_rms_m", p.max_fit_rms_m);
  return p;
}

ObjectTrackerParams trackerParams(const ros::NodeHandle& pnh)
{
  ObjectTrackerParams p;
  p.white_acceleration_psd_m2ps3 = declared(pnh, "white_acceleration_psd_m2ps3", p.white_acceleration_psd_m2ps3);
  p.initial_velocity_std_mps = declared(pnh, "initial_velocity_std_mps", p.initial_velocity_std_mps);
  p.measurement_std_m = declared(pnh, "measurement_std_m", p.measurement_std_m);
  p.footprint_covariance_weight = declared(pnh, "footprint_covariance_weight", p.footprint_covariance_weight);
  p.gate_chi2 = declared(pnh, "gate_chi2", p.gate_chi2);
  p.confirm_hits = declared(pnh, "confirm_hits", p.confirm_hits);
  p.max_misses = declared(pnh, "max_misses", p.max_misses);
  p.max_tentative_misses = declared(pnh, "max_tentative_misses", p.max_tentative_misses);
  p.max_position_std_m = declared(pnh, "max_position_std_m", p.max_position_std_m);
  p.max_init_speed_mps = declared(pnh, "max_init_speed_mps", p.max_init_speed_mps);
  p.reacquire_distance_m = declared(pnh, "reacquire_distance_m", p.reacquire_distance_m);
  p.max_reacquire_acceleration_mps2 = declared(pnh, "max_reacquire_acceleration_mps2", p.max_reacquire_acceleration_mps2);
  p.coast_merge_distance_m = declared(pnh, "coast_merge_distance_m", p.coast_merge_distance_m);
  p.stop_and_go_prior_s = declared(pnh, "stop_and_go_prior_s", p.stop_and_go_prior_s);
  p.min_birth_cells = declared(pnh, "min_birth_cells", p.min_birth_cells);
  p.steady_window_max_s = declared(pnh, "steady_window_max_s", p.steady_window_max_s);
  p.steady_window_min_s = declared(pnh, "steady_window_min_s", p.steady_window_min_s);
  p.steady_residual_sigmas = declared(pnh, "steady_residual_sigmas", p.steady_residual_sigmas);
  p.fragment_gap_cells = declared(pnh, "fragment_gap_cells", p.fragment_gap_cells);
  return p;
}

OccupancyPredictorParams predictorParams(const ros::NodeHandle& pnh)
{
  OccupancyPredictorParams p;
  p.horizon_max_s = declared(pnh, "horizon_max_s", p.horizon_max_s);
  p.horizon_step_s = declared(pnh, "horizon_step_s", p.horizon_step_s);
  const std::string mode = declared<std::string>(pnh, "mode", "tracked");
  if (mode == "tracked")
    p.mode = PredictionMode::kTracked;
  else if (mode == "paper_exact")
    p.mode = PredictionMode::kPaperExact;
  else
    throw std::invalid_argument("occupancy_prediction: mode must be 'tracked' or 'paper_exact', not '" + mode + "'");
  p.prediction_acceleration_psd_m2ps3 =
      declared(pnh, "prediction_acceleration_psd_m2ps3", p.prediction_acceleration_psd_m2ps3);
  p.blocked_static_probability = declared(pnh, "blocked_static_probability", p.blocked_static_probability);
  p.min_speed_mps = declared(pnh, "min_speed_mps", p.min_speed_mps);
  p.standing_speed_sigmas = declared(pnh, "standing_speed_sigmas", p.standing_speed_sigmas);
  p.paper_speed_mps = declared(pnh, "paper_speed_mps", p.paper_speed_mps);
  p.paper_heading_rad = declared(pnh, "paper_heading_deg", p.paper_heading_rad * 180.0 / M_PI) * M_PI / 180.0;
  p.paper_spread_growth_mps = declared(pnh, "paper_spread_growth_mps", p.paper_spread_growth_mps);
  p.kernel_radius_sigmas = declared(pnh, "kernel_radius_sigmas", p.kernel_radius_sigmas);
  p.min_cell_probability = declared(pnh, "min_cell_probability", p.min_cell_probability);
  p.free_as_unknown = declared(pnh, "free_as_unknown", p.free_as_unknown);
  const std::string err = p.validate();
  if (!err.empty())
    throw std::invalid_argument("occupancy_prediction: " + err);
  return p;
}

V2XObjectFusionParams fusionParams(const ros::NodeHandle& pnh)
{
  V2XObjectFusionParams p;
  p.max_age_s = declared(pnh, "v2x_max_age_s", p.max_age_s);
  p.gate_chi2 = declared(pnh, "v2x_gate_chi2", p.gate_chi2);
  p.association_std_m = declared(pnh, "v2x_association_std_m", p.association_std_m);
  p.acceleration_psd_m2ps3 = declared(pnh, "v2x_acceleration_psd_m2ps3", p.acceleration_psd_m2ps3);
  p.min_position_std_m = declared(pnh, "v2x_min_position_std_m", p.min_position_std_m);
  p.footprint_probability = declared(pnh, "v2x_footprint_probability", p.footprint_probability);
  p.pedestrian_size_m = declared(pnh, "v2x_pedestrian_size_m", p.pedestrian_size_m);
  p.own_station_id = static_cast<uint32_t>(std::max(0, declared(pnh, "v2x_own_station_id", 0)));
  const std::string err = p.validate();
  if (!err.empty())
    throw std::invalid_argument("occupancy_prediction: v2x_" + err);
  return p;
}

/*! Planar pose (x, y, yaw) of a transform. */
Eigen::Isometry2d planar(const geometry_msgs::Transform& t)
{
  const tf2::Quaternion q(t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w);
  double roll, pitch, yaw;
  tf2::Matrix3x3(q).getRPY(roll, pitch, yaw);
  Eigen::Isometry2d out = Eigen::Isometry2d::Identity();
  out.rotate(yaw);
  out.translation() = Eigen::Vector2d(t.translation.x, t.translation.y);
  return out;
}

/*! The upper-left 2x2 of a 6x6 row-major ROS covariance; false if unknown ([0] = -1) or invalid. */
bool planarCovariance(const boost::array<double, 36>& c, Eigen::Matrix2d& out)
{
  out << c[0], c[1], c[6], c[7];
  return c[0] >= 0.0 && out.allFinite() && out(0, 0) >= 0.0 && out(1, 1) >= 0.0;
}

/*! Every parameter of the chain; extractor and tracker values are validated by the pipeline. */
OccupancyPredictionPipelineParams pipelineParams(const ros::NodeHandle& pnh)
{
  OccupancyPredictionPipelineParams p;
  p.extractor = extractorParams(pnh);
  p.tracker = trackerParams(pnh);
  p.predictor = predictorParams(pnh);  // these two throw, naming the parameter
  p.fusion = fusionParams(pnh);
  p.update_period_s = declared(pnh, "update_period_s", p.update_period_s);
  const std::string err = p.validate();
  if (!err.empty())
    throw std::invalid_argument("occupancy_prediction: " + err);
  return p;
}

size_t nearestHorizon(const std::vector<double>& horizons, double t_s)
{
  size_t best = 0;
  for (size_t k = 1; k < horizons.size(); ++k)
    if (std::abs(horizons[k] - t_s) < std::abs(horizons[best] - t_s))
      best = k;
  return best;
}

InputDiagnostics::Thresholds gridDiagnosticDefaults()
{
  InputDiagnostics::Thresholds t;
  t.max_processing_ms = 100.0;  // extraction, tracking and 31 horizons; half of update_period_s 0.2
  t.no_input_error_s = 5.0;
  return t;
}

}  // namespace

OccupancyPredictionRos::OccupancyPredictionRos(ros::NodeHandle nh, ros::NodeHandle pnh)
  : pipeline_(pipelineParams(pnh)), diagnostics_(nh, pnh, "dynamic_grid", gridDiagnosticDefaults())
{
  display_horizon_s_ = declared(pnh, "display_horizon_s", display_horizon_s_);
  tf_timeout_s_ = pnh.param("tf_timeout_s", tf_timeout_s_);
  update_on_v2x_ = declared(pnh, "update_on_v2x", update_on_v2x_);
  sensor_frame_ = pnh.param("sensor_frame", sensor_frame_);
  const std::vector<double> h = pipeline_.horizons();
  display_index_ = nearestHorizon(h, display_horizon_s_);

  tracks_pub_ = nh.advertise<TrackedObjectArray>("tracked_objects", 5);
  markers_pub_ = nh.advertise<visualization_msgs::MarkerArray>("tracked_objects_markers", 5);
  prediction_pub_ = nh.advertise<PredictedOccupancy>("predicted_occupancy", 2);
  const double full_grid_period_s = pnh.param("full_grid_period_s", 0.0);
  const int band_rows = pnh.param("update_band_rows", 0);  // (< 0 taken for 0 by the publisher)
  grid_pub_ = OccupancyGridPublisher(nh, "predicted_grid", full_grid_period_s, 2, band_rows);
  v2x_grid_pub_ = OccupancyGridPublisher(nh, "v2x_grid", full_grid_period_s, 2, band_rows);
  reconfigure_ = std::make_unique<Reconfigurable<OccupancyPredictionConfig>>(
      pnh, "occupancy_prediction",
      [this](const ros::NodeHandle& p, const OccupancyPredictionConfig& c) { reconfigure(p, c); });
  tf_listener_ = std::make_unique<tf2_ros::TransformListener>(tf_buffer_, nh);
  // Without the static layer the layers hold the predicted dynamic occupancy alone (evaluation).
  const std::string static_topic = pnh.param<std::string>("static_grid_topic", "static_grid");
  if (pnh.param("use_static_layer", true))
  {
    static_sub_ = nh.subscribe(static_topic, 2, &OccupancyPredictionRos::staticCallback, this);
    static_updates_sub_ = nh.subscribe(static_topic + "_updates", 2, &OccupancyPredictionRos::staticUpdateCallback, this);
  }
  if (pnh.param("use_v2x", true))
    v2x_sub_ = nh.subscribe("rsu/objects", 5, &OccupancyPredictionRos::v2xCallback, this);
  dynamic_sub_ = nh.subscribe("dynamic_grid", 10, &OccupancyPredictionRos::dynamicCallback, this);
  // A dynamic_grid publishing with full_grid_period_s > 0 sends its changes in between.
  dynamic_updates_sub_ = nh.subscribe("dynamic_grid_updates", 10, &OccupancyPredictionRos::dynamicUpdateCallback, this);
  const OccupancyPredictionPipelineParams& p = pipeline_.params();
  ROS_INFO("occupancy_prediction: %zu horizons up to %.1f s (%s), update every %.2f s, display %.1f s", h.size(),
           p.predictor.horizon_max_s, p.predictor.mode == PredictionMode::kPaperExact ? "paper_exact" : "tracked",
           p.update_period_s, h[display_index_]);
}

void OccupancyPredictionRos::reconfigure(const ros::NodeHandle& pnh, const OccupancyPredictionConfig& config)
{
  // The load-time readers on the new values; nothing changes unless all of them are valid. The
  // tracks, the V2X objects and the static layer are kept; the next update uses the new values.
  pipeline_.setParams(pipelineParams(pnh));
  display_horizon_s_ = config.display_horizon_s;
  display_index_ = nearestHorizon(pipeline_.horizons(), display_horizon_s_);
  update_on_v2x_ = config.update_on_v2x;
}

void OccupancyPredictionRos::staticCallback(const nav_msgs::OccupancyGrid::ConstPtr& msg)
{
  GridGeometry sg;
  const std::string invalid = fromMapMetaData(*msg, sg);
  if (!invalid.empty())
  {
    ROS_ERROR_THROTTLE(5.0, "occupancy_prediction: static grid rejected (previous one kept): %s", invalid.c_str());
    return;
  }
  static_assembler_.setFull(msg);
  static_grid_ = msg;
}

void OccupancyPredictionRos::staticUpdateCallback(const map_msgs::OccupancyGridUpdate::ConstPtr& msg)
{
  const std::string refused = static_assembler_.apply(*msg);
  if (!refused.empty())
  {
    ROS_WARN_THROTTLE(5.0, "occupancy_prediction: static grid update refused: %s", refused.c_str());
    return;
  }
  static_grid_ = static_assembler_.current();
}

void OccupancyPredictionRos::dynamicUpdateCallback(const map_msgs::OccupancyGridUpdate::ConstPtr& msg)
{
  diagnostics_.received();
  const std::string refused = dynamic_assembler_.apply(*msg);
  if (!refused.empty())
  {
    diagnostics_.rejected("update refused: " + refused);
    ROS_WARN_THROTTLE(5.0, "occupancy_prediction: dynamic_grid update refused: %s", refused.c_str());
    return;
  }
  processDynamic(*dynamic_assembler_.current());
}

void OccupancyPredictionRos::updateStaticLayer(const GridGeometry& g, const std::string& frame,
                                               const ros::Time& stamp)
{
  if (!static_grid_)
  {
    static_p_.assign(g.size(), std::numeric_limits<float>::quiet_NaN());
    return;
  }
  // The static grid on the dynamic grid (same geometry: a copy; Gmapping's map: the cell under
  // each centre, via tf when the frames differ), again only when the map, the geometry or the
  // transform changed since the last time.
  Eigen::Isometry2d T = Eigen::Isometry2d::Identity();
  const std::string& static_frame = static_grid_->header.frame_id;
  if (!static_frame.empty() && static_frame != frame)
  {
    geometry_msgs::TransformStamped tf;
    std::string error;
    if (!lookupTransformNear(tf_buffer_, static_frame, frame, stamp, tf_timeout_s_, 0.5, tf, error))
    {
      ROS_WARN_THROTTLE(5.0, "occupancy_prediction: no transform %s -> %s for the static layer (%s); last one used",
                        frame.c_str(), static_frame.c_str(), error.c_str());
      if (static_p_.size() != g.size())
        static_p_.assign(g.size(), std::numeric_limits<float>::quiet_NaN());
      return;
    }
    T = planar(tf.transform);
  }
  if (static_cache_.map == static_grid_ && static_cache_.geometry == g &&
      T.isApprox(static_cache_.static_from_grid, 1e-9) && static_p_.size() == g.size())
    return;
  GridGeometry sg;
  fromMapMetaData(*static_grid_, sg);  // validated on arrival
  resampleNearest(sg, static_grid_->data, g, T, int8_t{ -1 }, static_bands_);
  static_p_.resize(g.size());
  for (size_t i = 0; i < static_p_.size(); ++i)
    static_p_[i] = ProbabilityBands::centre(static_bands_[i]);
  static_cache_ = { static_grid_, g, T };
}

void OccupancyPredictionRos::v2xCallback(const V2XObjectList::ConstPtr& msg)
{
  if (grid_frame_.empty())
  {
    ROS_WARN_THROTTLE(5.0, "occupancy_prediction: rsu/objects before the first dynamic_grid: list dropped");
    return;
  }
  geometry_msgs::TransformStamped tf;
  std::string error;
  if (!lookupTransformNear(tf_buffer_, grid_frame_, msg->header.frame_id, msg->header.stamp, tf_timeout_s_, 0.0, tf,
                           error))
  {
    ROS_WARN_THROTTLE(5.0, "occupancy_prediction: rsu/objects dropped: no transform %s -> %s at %.3f (%s)",
                      msg->header.frame_id.c_str(), grid_frame_.c_str(), msg->header.stamp.toSec(), error.c_str());
    return;
  }
  const Eigen::Isometry2d T = planar(tf.transform);
  const Eigen::Matrix2d R = T.linear();
  const double tf_yaw = std::atan2(R(1, 0), R(0, 0));
  std::vector<V2XObjectInput> reports;
  size_t rejected = 0;
  for (const V2XObject& o : msg->objects)
  {
    V2XObjectInput r;
    r.key = std::to_string(msg->station_id) + ":" + std::to_string(o.object_id);
    r.source_ids = o.source_ids;
    r.classification = o.classification <= V2XObject::CLASS_VEHICLE ? static_cast<ObjectClass>(o.classification) :
                                                                       ObjectClass::kUnknown;
    r.measurement_time_s = o.measurement_time.isZero() ? msg->header.stamp.toSec() : o.measurement_time.toSec();
    const Eigen::Vector2d p(o.pose.pose.position.x, o.pose.pose.position.y);
    const Eigen::Vector2d v(o.velocity.twist.linear.x, o.velocity.twist.linear.y);
    Eigen::Matrix2d P, V;
    // Unknown covariances: 1 m position std, 10 m/s velocity std (the OBU's own "unknown").
    if (!planarCovariance(o.pose.covariance, P))
      P = Eigen::Matrix2d::Identity();
    if (!planarCovariance(o.velocity.covariance, V))
      V = 100.0 * Eigen::Matrix2d::Identity();
    const auto& q = o.pose.pose.orientation;
    const double norm = std::sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w);
    double yaw = 0.0;
    if (norm > 1e-6 && std::isfinite(norm))
    {
      double roll, pitch;
      tf2::Matrix3x3(tf2::Quaternion(q.x / norm, q.y / norm, q.z / norm, q.w / norm)).getRPY(roll, pitch, yaw);
    }
    if (!p.allFinite() || !v.allFinite() || !std::isfinite(r.measurement_time_s) || !std::isfinite(yaw) ||
        !std::isfinite(o.dimensions.x) || !std::isfinite(o.dimensions.y))
    {
      ++rejected;
      continue;
    }
    r.position_m = T * p;
    r.velocity_mps = R * v;  // over ground: rotated only
    r.position_covariance_m2 = R * P * R.transpose();
    r.velocity_covariance_m2ps2 = R * V * R.transpose();
    r.yaw_rad = yaw + tf_yaw;
    r.length_m = o.dimensions.x;
    r.width_m = o.dimensions.y;
    r.existence = std::isfinite(o.existence_confidence) && o.existence_confidence > 0.f ? o.existence_confidence : 1.0;
    reports.push_back(std::move(r));
  }
  if (rejected)
    ROS_WARN_THROTTLE(5.0, "occupancy_prediction: %zu of %zu V2X objects with non-finite fields dropped", rejected,
                      msg->objects.size());
  // With news, the occupancy outputs at the list's stamp, so the V2X objects need not wait for
  // the next grid.
  if (!pipeline_.updateFromV2X(reports, msg->header.stamp.toSec(), update_on_v2x_))
    return;
  std_msgs::Header header = grid_header_;
  header.stamp.fromSec(pipeline_.last().stamp_s);
  publishUpdate(header, grid_info_);
}

void OccupancyPredictionRos::dynamicCallback(const nav_msgs::OccupancyGrid::ConstPtr& grid)
{
  diagnostics_.received();
  GridGeometry g;
  const std::string invalid = fromMapMetaData(*grid, g);
  if (!invalid.empty())
  {
    diagnostics_.rejected(invalid);
    ROS_ERROR_THROTTLE(5.0, "occupancy_prediction: dynamic_grid rejected: %s", invalid.c_str());
    return;
  }
  dynamic_assembler_.setFull(grid);
  processDynamic(*grid);
}

void OccupancyPredictionRos::processDynamic(const nav_msgs::OccupancyGrid& grid)
{
  const ros::WallTime started = ros::WallTime::now();
  GridGeometry g;
  fromMapMetaData(grid, g);  // validated on arrival
  const double stamp = grid.header.stamp.toSec();
  if (pipeline_.timeWentBack(stamp))  // (the pipeline resets itself on this grid)
    ROS_WARN_THROTTLE(5.0, "occupancy_prediction: time went backwards (to %.3f s): tracks reset", stamp);
  if (grid.header.frame_id != grid_frame_ && !grid_frame_.empty())
  {
    ROS_WARN_THROTTLE(5.0, "occupancy_prediction: dynamic_grid frame changed (%s -> %s): V2X objects reset",
                      grid_frame_.c_str(), grid.header.frame_id.c_str());
    pipeline_.resetV2X();
    static_cache_ = {};
  }
  grid_frame_ = grid.header.frame_id;
  if (!pipeline_.due(stamp))
    return;
  const OccupancyPredictor* previous = pipeline_.predictor();
  if (previous && (previous->geometry().width != g.width || previous->geometry().height != g.height))
    ROS_ERROR_THROTTLE(5.0, "occupancy_prediction: dynamic_grid changed size (%dx%d -> %dx%d); predicting on the new one",
                       previous->geometry().width, previous->geometry().height, g.width, g.height);
  updateStaticLayer(g, grid.header.frame_id, grid.header.stamp);

  // The lidar's position: the hidden half of a pedestrian lies away from it.
  Eigen::Vector2d sensor;
  bool have_sensor = false;
  if (!sensor_frame_.empty())
  {
    geometry_msgs::TransformStamped tf;
    std::string error;
    have_sensor = lookupTransformNear(tf_buffer_, grid.header.frame_id, sensor_frame_, grid.header.stamp,
                                      tf_timeout_s_, 0.5, tf, error);
    if (have_sensor)
      sensor = Eigen::Vector2d(tf.transform.translation.x, tf.transform.translation.y);
    else
      ROS_WARN_THROTTLE(5.0, "occupancy_prediction: no transform %s -> %s (%s): objects completed without the "
                        "sensor's position", sensor_frame_.c_str(), grid.header.frame_id.c_str(), error.c_str());
  }
  pipeline_.updateFromGrid(stamp, g, grid.data, have_sensor ? &sensor : nullptr);
  grid_header_ = grid.header;
  grid_info_ = grid.info;
  publishUpdate(grid.header, grid.info);
  diagnostics_.published();
  diagnostics_.processed((ros::WallTime::now() - started).toSec());
}

void OccupancyPredictionRos::publishUpdate(const std_msgs::Header& header, const nav_msgs::MapMetaData& info)
{
  const OccupancyPredictionPipeline::Update& update = pipeline_.last();
  // The tracks only at the tracker's updates: each one a measurement (the OBU forwards them as
  // such), not a state moved to a V2X list's stamp.
  if (update.from_grid)
    publishTracks(header, update);

  if (v2x_grid_pub_.wanted())
  {
    const std::string err = pipeline_.predictV2XLayer(v2x_bands_);
    if (err.empty())
      v2x_grid_pub_.publish(header, info, v2x_bands_);
  }
  const bool want_prediction = prediction_pub_.getNumSubscribers() > 0;
  const bool want_grid = grid_pub_.wanted();
  if (!want_prediction && !want_grid)
    return;
  const std::string err = pipeline_.predict(static_p_, bands_);
  if (!err.empty())
  {
    ROS_ERROR_THROTTLE(5.0, "occupancy_prediction: %s", err.c_str());
    return;
  }
  if (want_grid)
    grid_pub_.publish(header, info, bands_[display_index_]);
  if (want_prediction)
  {
    const OccupancyPredictor& predictor = *pipeline_.predictor();
    PredictedOccupancy out;
    out.header = header;
    out.info = info;
    out.mode = predictor.params().mode == PredictionMode::kPaperExact ? PredictedOccupancy::MODE_PAPER_EXACT :
                                                                         PredictedOccupancy::MODE_TRACKED;
    out.data.reserve(predictor.geometry().size() * bands_.size());
    for (size_t k = 0; k < bands_.size(); ++k)
    {
      out.horizons_s.push_back(static_cast<float>(predictor.horizons()[k]));
      out.data.insert(out.data.end(), bands_[k].begin(), bands_[k].end());
    }
    prediction_pub_.publish(out);
  }
}

void OccupancyPredictionRos::publishTracks(const std_msgs::Header& header,
                                           const OccupancyPredictionPipeline::Update& update)
{
  const std::vector<FusedObject>& objects = update.fused;
  TrackedObjectArray arr;
  arr.header = header;
  visualization_msgs::MarkerArray markers;
  visualization_msgs::Marker clear;
  clear.header = header;
  clear.action = visualization_msgs::Marker::DELETEALL;
  markers.markers.push_back(clear);
  for (size_t i = 0; i < objects.size(); ++i)
  {
    const FusedObject& fo = objects[i];
    arr.objects.push_back(toTrackedObject(fo, fo.lidar_index >= 0 ? &update.lidar_tracks[fo.lidar_index] : nullptr,
                                          update.moving[i], pipeline_.predictor()->geometry(), header.stamp.toSec()));
    if (fo.state != TrackState::kTentative)
      appendTrackMarkers(header, fo, arr.objects.back(), markers);
  }
  tracks_pub_.publish(arr);
  markers_pub_.publish(markers);
}

}  // namespace v2x_perception
