#pragma once

// STL
#include <cstdint>
#include <string>
#include <vector>

// v2x_perception
#include "v2x_perception/core/constant_velocity_filter.hpp"
#include "v2x_perception/core/object_extractor.hpp"

namespace v2x_perception
{
/*! Parameters of ObjectTracker. validate() returns "" or a message naming the field. */
struct ObjectTrackerParams
{
  //! Power spectral density of the white acceleration per axis [m^2/s^3]: smaller gives a
  //! smoother velocity (steady-state std roughly (4 q^3 r dt)^(1/4)), larger follows turns faster.
  double white_acceleration_psd_m2ps3 = 5e-4;
  //! Prior standard deviation of each velocity component of a new track [m/s].
  double initial_velocity_std_mps = 1.0;
  //! Measurement noise of a centroid, per axis [m]; added to the weighted cluster covariance.
  double measurement_std_m = 0.03;
  //! Weight of the cluster's own covariance in the measurement covariance (shape changes).
  double footprint_covariance_weight = 0.1;
  //! Association gate on the squared Mahalanobis distance (chi^2, 2 dof; 9.21 = 99 %).
  double gate_chi2 = 9.21;
  //! Hits (associated updates, the first included) after which a track is confirmed.
  int confirm_hits = 3;
  //! A confirmed track is deleted after this many consecutive misses, a young one sooner: one
  //! confirmed k updates ago after k (a fragment's track must not outlive the fragment).
  int max_misses = 5;
  //! A tentative track is deleted after this many consecutive misses.
  int max_tentative_misses = 1;
  //! A track whose position standard deviation (largest axis) exceeds this is deleted [m].
  double max_position_std_m = 1.0;
  //! Two-point initialisation: a track born at the previous update whose next detection lies
  //! outside the gate (it moves faster than the velocity prior allows: a 4 m/s cyclist goes 0.8 m
  //! in 0.2 s) takes the nearest unassociated detection within this speed times the time since,
  //! its velocity from the two [m/s]; 0 = off. 15 m/s covers cars in town.
  double max_init_speed_mps = 15.0;
  //! A confirmed track missed by the gated association takes the nearest free detection within
  //! this distance of its path from its last detection to its predicted position [m] (a walker
  //! who stopped, under half its speed since: its velocity from the two detections; else a Kalman
  //! update): a pedestrian who stops leaves the constant-velocity gate but is still the same
  //! object; 0 = off. A track standing since such a stop reaches a / 2 dt^2 farther (a walker who
  //! starts again: its velocity from the two detections) ...
  double reacquire_distance_m = 0.3;
  //! ... if the velocity change that implies stays within this acceleration a [m/s^2] (a walker
  //! stops from 1.3 m/s in about 0.3 s; a leftover behind a passing cyclist is no stop).
  double max_reacquire_acceleration_mps2 = 5.0;
  //! A free detection whose cells lie within this many cells of the footprint of a detection
  //! associated in the same update is a fragment of that object (the dynamic layer's leading
  //! edge of a walker, leftovers of an object that stopped), as is one whose centre lies within
  //! the extent of a confirmed track seen in it (Track::extent_m): no track is born from it;
  //! < 0 = off.
  int fragment_gap_cells = 3;
  //! Detections of fewer cells update tracks but start none: the two-cell remnants an object
  //! leaves in the dynamic layer when it stops (a pedestrian 20 m away still gives 3 echoes).
  int min_birth_cells = 3;
  //! Steady velocity (what the prediction uses): a constant-velocity line fitted to the track's
  //! detections over the longest window of at most this many seconds [s] ...
  double steady_window_max_s = 10.0;
  //! ... and at least this many [s] (shorter: the filter's velocity) ...
  double steady_window_min_s = 2.0;
  //! ... over which the detections' RMS distance from the line, and their mean over its last
  //! second, are within this many measurement_std_m (the object did move at constant velocity).
  //! After seconds of tracking the line knows the velocity far better than the filter, whose
  //! process noise must follow a pedestrian who stops.
  double steady_residual_sigmas = 2.0;
  //! A coasting track this near a confirmed track seen in the same update is deleted: it followed
  //! the same object or a fragment of it [m]; 0 = off. Below the 0.6-0.8 m between the centres of
  //! two walkers side by side.
  double coast_merge_distance_m = 0.5;
  //! Stop-and-go rates: seconds of walking and of standing without an event added to a track's
  //! record (one stop after a second of walking is no rate of one per second) [s].
  double stop_and_go_prior_s = 2.0;

  std::string validate() const;
};

/*! Life cycle of a track (numbers as in TrackedObject.msg). */
enum class TrackState : uint8_t
{
  kTentative = 0,  //!< born, fewer than confirm_hits hits
  kConfirmed = 1,  //!< confirmed and associated in the last update
  kCoasting = 2,   //!< confirmed, missed in the last update (predicted only)
};

/*! A detection's centre at its stamp. */
struct TimedPosition
{
  double stamp_s = 0.0;
  Eigen::Vector2d position_m = Eigen::Vector2d::Zero();
};

/*! Velocity of a constant-velocity line fitted to a track's recent detections. */
struct SteadyVelocity
{
  bool valid = false;  //!< false: no window of steady_window_min_s or more fits a line
  Eigen::Vector2d velocity_mps = Eigen::Vector2d::Zero();
  Eigen::Matrix2d covariance_m2ps2 = Eigen::Matrix2d::Zero();  //!< of the fitted velocity [m^2/s^2]
  double window_s = 0.0;                                        //!< time spanned by the fit [s]
};

/*! One tracked object. */
struct Track
{
  uint32_t id = 0;
  TrackState state = TrackState::kTentative;
  ConstantVelocityFilter filter;
  int hits = 0;                   //!< associated updates in total
  int misses = 0;                 //!< consecutive misses
  double first_stamp_s = 0.0;     //!< time of birth [s]
  double last_hit_stamp_s = 0.0;  //!< time of the last associated detection [s]
  DetectedObject last_detection;  //!< footprint and centroid of the last associated detection
  //! Detections since the motion last changed (two-point initialised, reacquired after a stop),
  //! at most steady_window_max_s old.
  std::vector<TimedPosition> history;
  //! Stop-and-go record: stops (reacquired slower after at least 1 s of walking) and restarts
  //! (faster after a stop) seen, seconds walked (faster than 0.3 m/s; since its last stop or
  //! restart) and stood since a stop, and the velocity it walked at before its last stop.
  int stops = 0;
  int restarts = 0;
  double walked_s = 0.0;
  double walked_since_event_s = 0.0;
  double stood_s = 0.0;
  bool standing = false;  //!< stopped and not started since
  Eigen::Vector2d walk_velocity_mps = Eigen::Vector2d::Zero();
  //! Largest radius (twice the largest standard deviation) of its detections [m]: no track is
  //! born this near it while it is seen (the remnants of a scooter that stopped are no objects).
  double extent_m = 0.0;

  double ageS(double now_s) const { return now_s - first_stamp_s; }
};

/*! A track's stop-and-go rates (valid once it stopped). */
struct StopAndGoRates
{
  bool valid = false;
  double stop_rate_hz = 0.0;   //!< stops per second walked
  double start_rate_hz = 0.0;  //!< restarts per second stood
};

/*!
 * Multi-object tracker: per update, every track is predicted to the stamp, detections are
 * associated by global nearest neighbour (pairs sorted by Mahalanobis distance, gated, each
 * track and detection used once), associated tracks are updated, a track born at the previous
 * update and missed now continues with a detection within max_init_speed_mps (two-point
 * initialisation), a confirmed track still missed takes a free detection within
 * reacquire_distance_m, the remaining detections give tentative tracks unless they are fragments
 * of an associated object; tracks are confirmed after confirm_hits hits and deleted after too
 * many misses or when their position covariance grows too large. One object gives one track.
 */
class ObjectTracker
{
public:
  /*! @throw std::invalid_argument if the params do not validate. */
  explicit ObjectTracker(const ObjectTrackerParams& params);

  /*! One frame of detections at stamp_s [s]. A stamp before the last one resets the tracker. */
  void update(double stamp_s, const std::vector<DetectedObject>& detections);
  void reset();

  const std::vector<Track>& tracks() const { return tracks_; }
  const ObjectTrackerParams& params() const { return params_; }
  /*! New parameters from the next update on; the tracks are kept. @throws std::invalid_argument if invalid. */
  void setParams(const ObjectTrackerParams& params);

  /*! Constant-velocity fit to the longest steady window of `t`'s history (see the params). */
  SteadyVelocity steadyVelocity(const Track& t) const;
  /*! The fit is consistent with the filter's velocity (squared Mahalanobis distance under both
   * covariances within gate_chi2): where they disagree (a track still settling, a manoeuvre the
   * window missed), the filter's is used. */
  bool agrees(const Track& t, const SteadyVelocity& s) const;
  /*! Rates of a track seen to stop: stops / (seconds walked + stop_and_go_prior_s), (restarts + 1)
   * / (seconds stood + stop_and_go_prior_s); not valid before its first stop. */
  StopAndGoRates stopAndGoRates(const Track& t) const;

  /*! Measurement covariance of a detection [m^2]. */
  Eigen::Matrix2d measurementCovariance(const DetectedObject& d) const;

private:
  ObjectTrackerParams params_;
  std::vector<Track> tracks_;
  uint32_t next_id_ = 1;
  double last_stamp_s_ = -1e300;
};

}  // namespace v2x_perception
