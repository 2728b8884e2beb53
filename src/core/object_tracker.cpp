#include "v2x_perception/core/object_tracker.hpp"

// STL
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <tuple>

// Eigen
#include <Eigen/Eigenvalues>

// v2x_perception
#include "v2x_perception/core/association.hpp"

namespace v2x_perception
{
std::string ObjectTrackerParams::validate() const
{
  auto positive = [](double v) { return v > 0.0 && std::isfinite(v); };
  if (!positive(white_acceleration_psd_m2ps3))
    return "white_acceleration_psd_m2ps3 must be > 0";
  if (!positive(initial_velocity_std_mps))
    return "initial_velocity_std_mps must be > 0";
  if (!positive(measurement_std_m))
    return "measurement_std_m must be > 0";
  if (!(footprint_covariance_weight >= 0.0 && std::isfinite(footprint_covariance_weight)))
    return "footprint_covariance_weight must be >= 0";
  if (!positive(gate_chi2))
    return "gate_chi2 must be > 0";
  if (confirm_hits < 1)
    return "confirm_hits must be >= 1";
  if (max_misses < 0)
    return "max_misses must be >= 0";
  if (max_tentative_misses < 0)
    return "max_tentative_misses must be >= 0";
  if (!positive(max_position_std_m))
    return "max_position_std_m must be > 0";
  if (!(max_init_speed_mps >= 0.0 && std::isfinite(max_init_speed_mps)))
    return "max_init_speed_mps must be >= 0";
  return "";
}

ObjectTracker::ObjectTracker(const ObjectTrackerParams& params) : params_(params)
{
  const std::string err = params_.validate();
  if (!err.empty())
    throw std::invalid_argument("ObjectTracker: " + err);
}

void ObjectTracker::reset()
{
  tracks_.clear();
  last_stamp_s_ = -1e300;
}

Eigen::Matrix2d ObjectTracker::measurementCovariance(const DetectedObject& d) const
{
  return params_.measurement_std_m * params_.measurement_std_m * Eigen::Matrix2d::Identity() +
         params_.footprint_covariance_weight * d.covariance_m2;
}

void ObjectTracker::update(double stamp_s, const std::vector<DetectedObject>& detections)
{
  if (stamp_s < last_stamp_s_)
    reset();
  last_stamp_s_ = stamp_s;
  for (Track& t : tracks_)
    t.filter.predict(stamp_s, params_.white_acceleration_psd_m2ps3);

  std::vector<Eigen::Matrix2d> r(detections.size());
  for (size_t j = 0; j < detections.size(); ++j)
    r[j] = measurementCovariance(detections[j]);

  // Global nearest neighbour over every gated pair.
  std::vector<CandidatePair> pairs;
  for (size_t i = 0; i < tracks_.size(); ++i)
    for (size_t j = 0; j < detections.size(); ++j)
    {
      const double d2 = tracks_[i].filter.mahalanobis2(detections[j].centroid_m, r[j]);
      if (d2 <= params_.gate_chi2)
        pairs.emplace_back(d2, i, j);
    }
  const std::vector<int> match = greedyAssign(pairs, tracks_.size(), detections.size());
  std::vector<char> det_used(detections.size(), 0);
  for (size_t i = 0; i < tracks_.size(); ++i)
  {
    Track& t = tracks_[i];
    if (match[i] < 0)
    {
      ++t.misses;
      if (t.state == TrackState::kConfirmed)
        t.state = TrackState::kCoasting;
      continue;
    }
    const size_t j = static_cast<size_t>(match[i]);
    det_used[j] = 1;
    t.filter.update(detections[j].centroid_m, r[j]);
    t.last_detection = detections[j];
    t.last_hit_stamp_s = stamp_s;
    ++t.hits;
    t.misses = 0;
    if (t.state != TrackState::kTentative || t.hits >= params_.confirm_hits)
      t.state = TrackState::kConfirmed;
  }
  // Two-point initialisation of tracks born at the previous update that missed now: the nearest
  // free detection within reach at max_init_speed_mps continues each (nearest pairs first).
  if (params_.max_init_speed_mps > 0.0)
  {
    std::vector<CandidatePair> reach;
    for (size_t i = 0; i < tracks_.size(); ++i)
    {
      const Track& t = tracks_[i];
      const double dt = stamp_s - t.last_hit_stamp_s;
      if (t.state != TrackState::kTentative || t.hits != 1 || t.misses != 1 || !(dt > 0.0))
        continue;
      for (size_t j = 0; j < detections.size(); ++j)
      {
        const double d = (detections[j].centroid_m - t.last_detection.centroid_m).norm();
        if (!det_used[j] && d <= params_.max_init_speed_mps * dt)
          reach.emplace_back(d * d, i, j);
      }
    }
    const std::vector<int> cont = greedyAssign(reach, tracks_.size(), detections.size());
    for (size_t i = 0; i < tracks_.size(); ++i)
    {
      if (cont[i] < 0)
        continue;
      Track& t = tracks_[i];
      const size_t j = static_cast<size_t>(cont[i]);
      det_used[j] = 1;
      t.filter = ConstantVelocityFilter::fromTwoPoints(t.last_detection.centroid_m, measurementCovariance(t.last_detection),
                                                       t.last_hit_stamp_s, detections[j].centroid_m, r[j], stamp_s);
      t.last_detection = detections[j];
      t.last_hit_stamp_s = stamp_s;
      ++t.hits;
      t.misses = 0;
      if (t.hits >= params_.confirm_hits)
        t.state = TrackState::kConfirmed;
    }
  }
  // Deletion: too many misses, or the position is no longer known well enough.
  const double max_var = params_.max_position_std_m * params_.max_position_std_m;
  tracks_.erase(std::remove_if(tracks_.begin(), tracks_.end(),
                               [&](const Track& t) {
                                 const int limit =
                                     t.state == TrackState::kTentative ? params_.max_tentative_misses : params_.max_misses;
                                 const double var =
                                     Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(t.filter.positionCovariance(),
                                                                                    Eigen::EigenvaluesOnly)
                                         .eigenvalues()
                                         .maxCoeff();
                                 return t.misses > limit || var > max_var;
                               }),
                tracks_.end());
  // Birth: every unassociated detection starts a tentative track.
  for (size_t j = 0; j < detections.size(); ++j)
    if (!det_used[j])
    {
      Track t{ next_id_++,
               TrackState::kTentative,
               ConstantVelocityFilter(detections[j].centroid_m, r[j], params_.initial_velocity_std_mps, stamp_s),
               1,
               0,
               stamp_s,
               stamp_s,
               detections[j] };
      if (params_.confirm_hits <= 1)
        t.state = TrackState::kConfirmed;
      tracks_.push_back(std::move(t));
    }
}

}  // namespace v2x_perception
