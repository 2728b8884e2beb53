#include "v2x_perception/core/object_tracker.hpp"

// STL
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <tuple>

// Eigen
#include <Eigen/Cholesky>

// v2x_perception
#include "v2x_perception/core/association.hpp"
#include "v2x_perception/core/covariance_2d.hpp"

namespace v2x_perception
{
namespace
{
/*! True if a cell of `a` lies within `gap` cells (Chebyshev) of a cell of `b`. */
bool cellsWithin(const std::vector<FootprintCell>& a, const std::vector<FootprintCell>& b, int gap)
{
  auto box = [](const std::vector<FootprintCell>& v, int* lo_hi) {
    lo_hi[0] = lo_hi[1] = std::numeric_limits<int>::max();
    lo_hi[2] = lo_hi[3] = std::numeric_limits<int>::min();
    for (const FootprintCell& c : v)
    {
      lo_hi[0] = std::min(lo_hi[0], c.x);
      lo_hi[1] = std::min(lo_hi[1], c.y);
      lo_hi[2] = std::max(lo_hi[2], c.x);
      lo_hi[3] = std::max(lo_hi[3], c.y);
    }
  };
  int ba[4], bb[4];
  box(a, ba);
  box(b, bb);
  if (a.empty() || b.empty() || ba[0] > bb[2] + gap || bb[0] > ba[2] + gap || ba[1] > bb[3] + gap ||
      bb[1] > ba[3] + gap)
    return false;
  for (const FootprintCell& p : a)
    for (const FootprintCell& q : b)
      if (std::abs(p.x - q.x) <= gap && std::abs(p.y - q.y) <= gap)
        return true;
  return false;
}

//! The steady velocity's line must hold over this last part of its window [s].
constexpr double kSteadyEndS = 1.0;

//! Reacquired tracks faster than this [m/s] that went under half their speed have stopped; slower
//! ones that stopped before and went faster than this and twice their speed have started again.
constexpr double kStopFromSpeedMps = 0.3;

//! A stop counts for the stop-and-go record after at least this much walking [s].
constexpr double kWalkBeforeStopS = 1.0;

/*! Stop-and-go record: the track walks again after a stop. */
void restartWalking(Track& t)
{
  t.standing = false;
  ++t.restarts;
  t.walked_since_event_s = 0.0;
}

/*! Twice a detection's largest standard deviation [m] (a uniform disc's radius). */
double detectionRadius(const DetectedObject& d)
{
  return 2.0 * std::sqrt(std::max(0.0, largestEigenvalue(d.covariance_m2)));
}

/*! Distance from q to the segment a-b. */
double distanceToSegment(const Eigen::Vector2d& q, const Eigen::Vector2d& a, const Eigen::Vector2d& b)
{
  const Eigen::Vector2d ab = b - a;
  const double len2 = ab.squaredNorm();
  const double s = len2 > 0.0 ? std::clamp((q - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (q - (a + s * ab)).norm();
}
}  // namespace

std::string ObjectTrackerParams::validate() const
{
  auto positive = [](double v) { return v > 0.0 && std::isfinite(v); };
  auto nonNegative = [](double v) { return v >= 0.0 && std::isfinite(v); };
  if (!positive(white_acceleration_psd_m2ps3))
    return "white_acceleration_psd_m2ps3 must be > 0";
  if (!positive(initial_velocity_std_mps))
    return "initial_velocity_std_mps must be > 0";
  if (!positive(measurement_std_m))
    return "measurement_std_m must be > 0";
  if (!nonNegative(footprint_covariance_weight))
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
  if (!nonNegative(max_init_speed_mps))
    return "max_init_speed_mps must be >= 0";
  if (!nonNegative(reacquire_distance_m))
    return "reacquire_distance_m must be >= 0";
  if (!nonNegative(steady_window_max_s))
    return "steady_window_max_s must be >= 0";
  if (!positive(steady_window_min_s))
    return "steady_window_min_s must be > 0";
  if (!positive(steady_residual_sigmas))
    return "steady_residual_sigmas must be > 0";
  if (min_birth_cells < 1)
    return "min_birth_cells must be >= 1";
  if (!nonNegative(coast_merge_distance_m))
    return "coast_merge_distance_m must be >= 0";
  if (!positive(max_reacquire_acceleration_mps2))
    return "max_reacquire_acceleration_mps2 must be > 0";
  if (!positive(stop_and_go_prior_s))
    return "stop_and_go_prior_s must be > 0";
  return "";
}

ObjectTracker::ObjectTracker(const ObjectTrackerParams& params) : params_(params)
{
  const std::string err = params_.validate();
  if (!err.empty())
    throw std::invalid_argument("ObjectTracker: " + err);
}

void ObjectTracker::setParams(const ObjectTrackerParams& params)
{
  const std::string err = params.validate();
  if (!err.empty())
    throw std::invalid_argument("ObjectTracker: " + err);
  params_ = params;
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
  {
    // (Accounted with the motion of the last update: a new stop or start counts from now.)
    const double dt = stamp_s - t.filter.stamp();
    if (t.standing && t.filter.speed() > kStopFromSpeedMps)
      restartWalking(t);  // found by the filter (a slow start inside the gate)
    if (t.standing)
      t.stood_s += dt;
    else if (t.filter.speed() > kStopFromSpeedMps)
    {
      t.walked_s += dt;
      t.walked_since_event_s += dt;
    }
    t.filter.predict(stamp_s, params_.white_acceleration_psd_m2ps3);
  }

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
  // Bookkeeping of track t taking detection j; `restart`: its motion changed (the filter was
  // reinitialised from two points), the steady-velocity history starts again from those two.
  auto hit = [&](Track& t, size_t j, bool restart) {
    det_used[j] = 1;
    if (restart)
      t.history.assign(1, { t.last_hit_stamp_s, t.last_detection.centroid_m });
    t.history.push_back({ stamp_s, detections[j].centroid_m });
    const double oldest = stamp_s - params_.steady_window_max_s;
    size_t drop = 0;
    while (drop < t.history.size() && t.history[drop].stamp_s < oldest - 1e-9)
      ++drop;
    t.history.erase(t.history.begin(), t.history.begin() + static_cast<std::ptrdiff_t>(drop));
    t.last_detection = detections[j];
    t.extent_m = std::max(t.extent_m, detectionRadius(detections[j]));
    t.last_hit_stamp_s = stamp_s;
    ++t.hits;
    t.misses = 0;
  };
  // The filter of what track t did from its last detection to detection j (two points).
  auto sinceLast = [&](const Track& t, size_t j) {
    return ConstantVelocityFilter::fromTwoPoints(t.last_detection.centroid_m, measurementCovariance(t.last_detection),
                                                 t.last_hit_stamp_s, detections[j].centroid_m, r[j], stamp_s);
  };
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
    t.filter.update(detections[j].centroid_m, r[j]);
    hit(t, j, false);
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
      t.filter = sinceLast(t, j);
      hit(t, j, true);
      if (t.hits >= params_.confirm_hits)
        t.state = TrackState::kConfirmed;
    }
  }
  // A confirmed track still missed takes the nearest free detection near its path since its last
  // detection (it stopped or slowed down there, or turned at its end). If slower since, its velocity
  // is what it did since (two points): a Kalman update would take seconds to stop a track that
  // has stopped.
  std::vector<char> reserved(detections.size(), 0);
  if (params_.reacquire_distance_m > 0.0)
  {
    std::vector<CandidatePair> near;
    for (size_t i = 0; i < tracks_.size(); ++i)
    {
      const Track& t = tracks_[i];
      if (t.state != TrackState::kCoasting || t.misses == 0 || !(stamp_s > t.last_hit_stamp_s))
        continue;
      const double dt = stamp_s - t.last_hit_stamp_s;
      // A walker who stopped may also have started again: as far as the acceleration allows.
      const double reach = params_.reacquire_distance_m +
                           (t.standing ? 0.5 * params_.max_reacquire_acceleration_mps2 * dt * dt : 0.0);
      for (size_t j = 0; j < detections.size(); ++j)
      {
        const Eigen::Vector2d& z = detections[j].centroid_m;
        const double d = distanceToSegment(z, t.last_detection.centroid_m, t.filter.position());
        if (det_used[j] || d > reach)
          continue;
        // What it did since must be possible (a 4 m/s cyclist does not stop within 0.4 s); if not
        // yet, the detection is kept from starting a track of its own: the next update may tell.
        const Eigen::Vector2d v = (z - t.last_detection.centroid_m) / dt;
        if ((v - t.filter.velocity()).norm() <= params_.max_reacquire_acceleration_mps2 * dt)
          near.emplace_back(d * d, i, j);
        else
          reserved[j] = 1;
      }
    }
    const std::vector<int> taken = greedyAssign(near, tracks_.size(), detections.size());
    for (size_t i = 0; i < tracks_.size(); ++i)
    {
      if (taken[i] < 0)
        continue;
      Track& t = tracks_[i];
      const size_t j = static_cast<size_t>(taken[i]);
      ConstantVelocityFilter since = sinceLast(t, j);
      // Stopped (a walker under half its speed since) or started again (one that stopped, over
      // twice it): its velocity is what it did since. Otherwise a Kalman update: a centre that
      // jumped (an arc completed differently) says nothing about the speed of a slow walker.
      const double before = t.filter.speed(), after = since.speed();
      const bool stopped = before > kStopFromSpeedMps && after < 0.5 * before;
      const bool started = t.standing && before < kStopFromSpeedMps && after > kStopFromSpeedMps && after > 2.0 * before;
      const bool changed = stopped || started;
      // (A stop after less than kWalkBeforeStopS of walking is a new track's settling velocity.)
      if (stopped && t.walked_since_event_s >= kWalkBeforeStopS)
      {
        ++t.stops;
        t.standing = true;
        t.walk_velocity_mps = t.filter.velocity();
        t.walked_since_event_s = 0.0;
      }
      else if (started)
        restartWalking(t);
      if (changed)
        t.filter = since;
      else
        t.filter.update(detections[j].centroid_m, r[j]);
      hit(t, j, changed);
      t.state = TrackState::kConfirmed;
    }
  }
  // Deletion: too many misses (young tracks sooner), the position no longer known well enough, or
  // a coasting track next to one seen now (it followed the same object, or a fragment of it).
  const double max_var = params_.max_position_std_m * params_.max_position_std_m;
  auto doomed = [&](const Track& t) {
    const int limit = t.state == TrackState::kTentative ? params_.max_tentative_misses :
                                                          std::min(params_.max_misses, t.hits - params_.confirm_hits + 1);
    if (t.misses > limit || largestEigenvalue(t.filter.positionCovariance()) > max_var)
      return true;
    if (t.state != TrackState::kCoasting || !(params_.coast_merge_distance_m > 0.0))
      return false;
    for (const Track& seen : tracks_)
      if (seen.misses == 0 && seen.state == TrackState::kConfirmed &&
          (seen.filter.position() - t.filter.position()).norm() < params_.coast_merge_distance_m)
        return true;
    return false;
  };
  std::vector<char> drop(tracks_.size());
  for (size_t i = 0; i < tracks_.size(); ++i)
    drop[i] = doomed(tracks_[i]);
  size_t kept = 0;
  for (size_t i = 0; i < tracks_.size(); ++i)
    if (!drop[i])
    {
      if (kept != i)  // (a self-move would empty the footprints)
        tracks_[kept] = std::move(tracks_[i]);
      ++kept;
    }
  tracks_.erase(tracks_.begin() + static_cast<std::ptrdiff_t>(kept), tracks_.end());
  // Birth: every unassociated detection large enough and no fragment of an associated one starts
  // a tentative track.
  std::vector<size_t> associated;
  for (size_t j = 0; j < detections.size(); ++j)
    if (det_used[j])
      associated.push_back(j);
  auto fragment = [&](const DetectedObject& d) {
    if (params_.fragment_gap_cells < 0)
      return false;
    for (const Track& t : tracks_)
      if (t.state == TrackState::kConfirmed && t.misses == 0 &&
          (d.centroid_m - t.filter.position()).norm() < t.extent_m)
        return true;
    for (size_t k : associated)
      if (cellsWithin(d.cells, detections[k].footprint.empty() ? detections[k].cells : detections[k].footprint,
                      params_.fragment_gap_cells))
        return true;
    return false;
  };
  for (size_t j = 0; j < detections.size(); ++j)
    if (!det_used[j] && !reserved[j] && static_cast<int>(detections[j].cells.size()) >= params_.min_birth_cells &&
        !fragment(detections[j]))
    {
      Track t{ next_id_++,
               TrackState::kTentative,
               ConstantVelocityFilter(detections[j].centroid_m, r[j], params_.initial_velocity_std_mps, stamp_s),
               1,
               0,
               stamp_s,
               stamp_s,
               detections[j],
               { { stamp_s, detections[j].centroid_m } } };
      if (params_.confirm_hits <= 1)
        t.state = TrackState::kConfirmed;
      tracks_.push_back(std::move(t));
    }
}

SteadyVelocity ObjectTracker::steadyVelocity(const Track& t) const
{
  SteadyVelocity out;
  const std::vector<TimedPosition>& h = t.history;
  if (h.size() < 4 || params_.steady_window_max_s < params_.steady_window_min_s)
    return out;
  const double now = h.back().stamp_s;
  const double max_rms = params_.steady_residual_sigmas * params_.measurement_std_m;
  // Windows ending now, from the longest down (each half the last): the first whose detections
  // lie on a line.
  for (double window = std::min(params_.steady_window_max_s, now - h.front().stamp_s);
       window >= params_.steady_window_min_s - 1e-9; window *= 0.5)
  {
    size_t first = h.size();
    while (first > 0 && h[first - 1].stamp_s >= now - window - 1e-9)
      --first;
    const size_t n = h.size() - first;
    if (n < 4)
      break;
    double mt = 0.0;
    Eigen::Vector2d mp = Eigen::Vector2d::Zero();
    for (size_t k = first; k < h.size(); ++k)
    {
      mt += h[k].stamp_s - now;
      mp += h[k].position_m;
    }
    mt /= static_cast<double>(n);
    mp /= static_cast<double>(n);
    double stt = 0.0;
    Eigen::Vector2d stp = Eigen::Vector2d::Zero();
    for (size_t k = first; k < h.size(); ++k)
    {
      const double dt = h[k].stamp_s - now - mt;
      stt += dt * dt;
      stp += dt * (h[k].position_m - mp);
    }
    if (!(stt > 0.0))
      break;
    const Eigen::Vector2d v = stp / stt;
    double sse = 0.0;
    for (size_t k = first; k < h.size(); ++k)
      sse += (h[k].position_m - mp - v * (h[k].stamp_s - now - mt)).squaredNorm();
    // Residual variance per axis (two parameters per axis fitted), floored at a quarter of the
    // measurement variance: a handful of points can lie on a line by chance.
    const double s2 = std::max(sse / (2.0 * static_cast<double>(n) - 4.0),
                               0.25 * params_.measurement_std_m * params_.measurement_std_m);
    if (!(std::sqrt(sse / static_cast<double>(n)) <= max_rms))
      continue;
    // ... and the line must hold at its end, where the prediction starts: the detections of the
    // last second lie on both sides of it (a slow turn bends only the last few).
    Eigen::Vector2d recent = Eigen::Vector2d::Zero();
    int m = 0;
    for (size_t k = h.size(); k-- > first && h[k].stamp_s >= now - kSteadyEndS - 1e-9; ++m)
      recent += h[k].position_m - mp - v * (h[k].stamp_s - now - mt);
    if (m > 0 && (recent / m).norm() > max_rms / std::sqrt(static_cast<double>(m)))
      continue;
    out.valid = true;
    out.velocity_mps = v;
    out.window_s = h.back().stamp_s - h[first].stamp_s;
    // The least-squares variance takes the detections' errors for independent; they are not (the
    // grid integrates over scans, a centre drifts as cells turn dynamic): at least that of two
    // independent detections at the window's ends.
    const double ends = 2.0 * params_.measurement_std_m * params_.measurement_std_m / (out.window_s * out.window_s);
    out.covariance_m2ps2 = std::max(s2 / stt, ends) * Eigen::Matrix2d::Identity();
    return out;
  }
  return out;
}

StopAndGoRates ObjectTracker::stopAndGoRates(const Track& t) const
{
  StopAndGoRates out;
  if (t.stops == 0)
    return out;
  out.valid = true;
  out.stop_rate_hz = t.stops / (t.walked_s + params_.stop_and_go_prior_s);
  // One restart in the prior: a walker who stopped may go on, the less likely the longer it stands.
  out.start_rate_hz = (t.restarts + 1) / (t.stood_s + params_.stop_and_go_prior_s);
  return out;
}

bool ObjectTracker::agrees(const Track& t, const SteadyVelocity& s) const
{
  const Eigen::Vector2d d = s.velocity_mps - t.filter.velocity();
  const Eigen::Matrix2d c = s.covariance_m2ps2 + t.filter.velocityCovariance();
  return s.valid && d.dot(c.ldlt().solve(d)) <= params_.gate_chi2;
}

}  // namespace v2x_perception
