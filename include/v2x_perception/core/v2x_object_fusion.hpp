#pragma once

// STL
#include <cstdint>
#include <map>
#include <string>
#include <vector>

// Eigen
#include <Eigen/Core>

// v2x_perception
#include "v2x_perception/core/grid_geometry.hpp"
#include "v2x_perception/core/object_extractor.hpp"
#include "v2x_perception/core/object_tracker.hpp"
#include "v2x_perception/core/occupancy_predictor.hpp"

namespace v2x_perception
{
/*! Object classes, numbered as V2XObject.msg's CLASS_* constants. */
enum class ObjectClass : uint8_t
{
  kUnknown = 0,
  kPedestrian = 1,
  kBicycle = 2,
  kVehicle = 3,
};

/*! An object reported over V2X (the RSU's list), already in the grid frame. */
struct V2XObjectInput
{
  //! Stable identity of the reported object: "<sending station>:<object id>".
  std::string key;
  //! The stations' objects it was fused from ("station:object"); empty = just `key`.
  std::vector<std::string> source_ids;
  ObjectClass classification = ObjectClass::kUnknown;
  double measurement_time_s = 0.0;  //!< time the state refers to [s]
  Eigen::Vector2d position_m = Eigen::Vector2d::Zero();
  Eigen::Matrix2d position_covariance_m2 = Eigen::Matrix2d::Identity();
  Eigen::Vector2d velocity_mps = Eigen::Vector2d::Zero();
  Eigen::Matrix2d velocity_covariance_m2ps2 = Eigen::Matrix2d::Identity();
  double length_m = 0.0;  //!< along yaw, 0 = unknown (a class prior is used)
  double width_m = 0.0;   //!< across yaw, 0 = unknown
  double yaw_rad = 0.0;   //!< orientation in the grid frame
  double existence = 1.0; //!< probability that the object exists [0, 1]
};

/*! Parameters of V2XObjectFusion. validate() returns "" or a message naming the field. */
struct V2XObjectFusionParams
{
  //! Objects whose measurement is older than this at the grid update are dropped [s].
  double max_age_s = 1.0;
  //! Association gate on the squared Mahalanobis distance of a lidar track and a V2X object,
  //! with the sum of both position covariances (chi^2, 2 dof; 13.8 = 99.9 %).
  double gate_chi2 = 13.8;
  //! Position standard deviation per axis added to both in the association only [m]: a lidar
  //! cluster's centroid sits up to ~0.2 m toward its sensor (it sees the near side), and the V2X
  //! object comes from another vehicle's sensor on another side.
  double association_std_m = 0.2;
  //! Position variance added per axis while a V2X object is moved to the grid stamp: psd dt^3/3
  //! (white acceleration) [m^2/s^3].
  double acceleration_psd_m2ps3 = 0.5;
  //! Floor of a reported position standard deviation per axis [m] (a zero covariance is not a
  //! measurement: the sender's localisation alone is worth more than that).
  double min_position_std_m = 0.05;
  //! Class-size priors for objects reported without dimensions: footprint length x width [m].
  double pedestrian_size_m = 0.5;
  double bicycle_length_m = 1.8, bicycle_width_m = 0.6;
  double vehicle_length_m = 4.5, vehicle_width_m = 1.8;
  double unknown_size_m = 0.5;
  //! Occupancy probability of the cells of a V2X object's footprint (times its existence) [p].
  double footprint_probability = 0.9;
  //! This vehicle's station id (0 = unknown): reports fused only from its own objects are the
  //! RSU echoing what this vehicle sent, not news, and are dropped.
  uint32_t own_station_id = 0;

  std::string validate() const;
};

/*! Where a fused track's state comes from (bit mask, as TrackedObject.msg's SOURCE_*). */
enum SourceBits : uint8_t
{
  kSourceLidar = 1,
  kSourceV2X = 2,
};

/*! One object the prediction holds after fusion: a lidar track, a V2X object, or both. */
struct FusedObject
{
  uint32_t id = 0;                //!< the lidar track's id; V2X-only objects get ids of their own
  uint8_t source = kSourceLidar;  //!< SourceBits
  TrackState state = TrackState::kConfirmed;
  ObjectClass classification = ObjectClass::kUnknown;
  std::vector<std::string> v2x_source_ids;
  double length_m = 0.0, width_m = 0.0, yaw_rad = 0.0;
  int lidar_index = -1;           //!< index into the lidar tracks, -1 for V2X-only
  PredictionObject prediction;    //!< footprint (grid cells), offset, velocity and covariances
  Eigen::Vector2d position_m = Eigen::Vector2d::Zero();  //!< fused centre [m]
};

/*!
 * Brings the V2X objects of the RSU into the ego's tracks (project issue 15).
 *
 * The newest report of each object (by `key`) is kept until it is older than max_age_s. At each
 * grid update every report is moved to the grid stamp (constant velocity, covariance
 * P_pp + dt (P_pv + P_vp) + dt^2 P_vv + psd dt^3/3 I) and associated with the lidar tracks by
 * global nearest neighbour on the Mahalanobis distance with the summed position covariances,
 * one to one, gated. An associated pair becomes one object (source lidar + V2X): the lidar's
 * footprint, the state fused by covariance intersection, which stays consistent whatever the
 * correlation of the two (the RSU's list can contain what this vehicle sent it). An unassociated
 * report that falls in the gate of a lidar track already matched to another report is absorbed
 * into that track (its source ids added): the RSU may not have merged what two vehicles saw of
 * one pedestrian, and one object must stay one track. Any other report becomes a V2X-only
 * object: a class-size footprint (or its reported dimensions) about its
 * position, spread by its position covariance, with its velocity and velocity covariance, so the
 * predictor treats it like any track. V2X-only ids are stable per key while the key is reported.
 */
class V2XObjectFusion
{
public:
  /*! @throw std::invalid_argument if the params do not validate. */
  explicit V2XObjectFusion(const V2XObjectFusionParams& params);

  /*! True if every source of `report` is a `own_station_id` object (an echo of this vehicle). */
  bool isEcho(const V2XObjectInput& report) const;

  /*! Reports received (any order); a report older than what is held for its key, and echoes of
   * this vehicle's own objects, are ignored. Returns how many are news: a new key, or a newer
   * measurement than the one held (an RSU repeats its objects every cycle). */
  size_t addReports(const std::vector<V2XObjectInput>& reports);

  /*!
   * The objects at a grid update: one per lidar track (fused where associated) and one per
   * unassociated V2X report. Reports older than max_age_s at stamp_s are dropped for good.
   * @param lidar_tracks the ego's tracks after its update at stamp_s.
   * @param lidar_objects their PredictionObject (footprint, covariances), same order.
   */
  std::vector<FusedObject> fuse(double stamp_s, const GridGeometry& geometry, const std::vector<Track>& lidar_tracks,
                                const std::vector<PredictionObject>& lidar_objects);

  void reset();
  size_t reportCount() const { return reports_.size(); }
  const V2XObjectFusionParams& params() const { return params_; }
  /*! New parameters from the next update on; the held objects are kept. @throws std::invalid_argument if invalid. */
  void setParams(const V2XObjectFusionParams& params);

  /*! The footprint length x width [m] used for a report (its dimensions, else the class prior). */
  Eigen::Vector2d footprintSize(const V2XObjectInput& report) const;

  /*!
   * Cells whose centre lies in a length x width rectangle (vehicles) or the ellipse inscribed in
   * it (everything else), rotated by yaw, about centre; each with probability p; at least the
   * cell of the centre. Cells may lie outside the grid (the predictor clips).
   */
  static std::vector<FootprintCell> footprintCells(const GridGeometry& geometry, const Eigen::Vector2d& centre_m,
                                                   double length_m, double width_m, double yaw_rad, bool elliptic,
                                                   float p);

  /*!
   * Covariance intersection of two Gaussian estimates (a, A) and (b, B): the weight w in [0, 1]
   * that minimises det((w A^-1 + (1 - w) B^-1)^-1).
   * @param[out] fused mean, @param[out] fused_cov covariance.
   */
  static void covarianceIntersection(const Eigen::Vector2d& a, const Eigen::Matrix2d& A, const Eigen::Vector2d& b,
                                     const Eigen::Matrix2d& B, Eigen::Vector2d& fused, Eigen::Matrix2d& fused_cov);

private:
  V2XObjectFusionParams params_;
  std::map<std::string, V2XObjectInput> reports_;
  std::map<std::string, uint32_t> v2x_ids_;
  uint32_t next_v2x_id_ = 0x80000000u;  //!< V2X-only ids from 2^31 up: never a lidar track's id
};

}  // namespace v2x_perception
