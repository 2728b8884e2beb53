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
  //! A confirmed track is deleted after this many consecutive misses.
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

  std::string validate() const;
};

/*! Life cycle of a track (numbers as in TrackedObject.msg). */
enum class TrackState : uint8_t
{
  kTentative = 0,  //!< born, fewer than confirm_hits hits
  kConfirmed = 1,  //!< confirmed and associated in the last update
  kCoasting = 2,   //!< confirmed, missed in the last update (predicted only)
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

  double ageS(double now_s) const { return now_s - first_stamp_s; }
};

/*!
 * Multi-object tracker: per update, every track is predicted to the stamp, detections are
 * associated by global nearest neighbour (pairs sorted by Mahalanobis distance, gated, each
 * track and detection used once), associated tracks are updated, a track born at the previous
 * update and missed now continues with a detection within max_init_speed_mps (two-point
 * initialisation), the remaining detections give tentative tracks; tracks are confirmed after confirm_hits hits and deleted after too many
 * misses or when their position covariance grows too large.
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

  /*! Measurement covariance of a detection [m^2]. */
  Eigen::Matrix2d measurementCovariance(const DetectedObject& d) const;

private:
  ObjectTrackerParams params_;
  std::vector<Track> tracks_;
  uint32_t next_id_ = 1;
  double last_stamp_s_ = -1e300;
};

}  // namespace v2x_perception
