#pragma once

// STL
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

// Eigen
#include <Eigen/Core>

// v2x_perception
#include "v2x_perception/core/grid_geometry.hpp"
#include "v2x_perception/core/object_extractor.hpp"
#include "v2x_perception/core/probability_bands.hpp"

namespace v2x_perception
{
/*! How the motion of an object is modelled. */
enum class PredictionMode : uint8_t
{
  kTracked = 0,     //!< estimated velocity and its covariance (tracker)
  kPaperExact = 1,  //!< the paper: known speed and direction for every object, fixed spread growth
};

/*! Parameters of OccupancyPredictor. validate() returns "" or a message naming the field. */
struct OccupancyPredictorParams
{
  double horizon_max_s = 30.0;   //!< last horizon [s] (horizons 0, step, ..., max)
  double horizon_step_s = 1.0;   //!< spacing of the horizons [s]
  PredictionMode mode = PredictionMode::kTracked;
  //! Tracked mode: position variance added per axis is psd * t^3 / 3 (white acceleration)
  //! [m^2/s^3]. Smaller than the tracker's: over 30 s the tracker's value would spread a
  //! pedestrian over tens of metres.
  double prediction_acceleration_psd_m2ps3 = 1e-5;
  //! Tracked mode: slower objects are predicted to stand still [m/s] ...
  double min_speed_mps = 0.03;
  //! ... as are objects whose speed is below this many of its standard deviations.
  double standing_speed_sigmas = 2.0;
  //! Paper mode: the known speed [m/s] and direction [rad, ccw from x] of every object.
  double paper_speed_mps = 0.1;
  double paper_heading_rad = 1.5707963267948966;
  //! Paper mode: isotropic spread standard deviation grows by this per second [m/s].
  double paper_spread_growth_mps = 0.005;
  //! Static cells at or above this probability are obstacles (walls, parked cars; 0.75 = band
  //! 100): no dynamic occupancy is predicted on them, an object's mass there is spread over its
  //! other cells in proportion (up to 80 % of it; more is dropped) [p]; 0 = off.
  double blocked_static_probability = 0.75;
  //! Gaussian kernels are cut at this many standard deviations (then renormalised: mass kept).
  double kernel_radius_sigmas = 3.0;
  //! Object contributions below this are not combined into the banded layers [p]: kernels are
  //! cut where they fall below it, objects spread thinner are skipped. Far below the 0.1 edge of
  //! band 20 (ten overlapping objects at the cut add up to 0.05); predictObject() keeps them all.
  double min_cell_probability = 5e-3;
  //! Export free cells as -1, like the dynamic grid's free_as_unknown.
  bool free_as_unknown = false;

  std::string validate() const;
  /*! 0, step, 2 step, ... up to and including max (within 1e-9 s). */
  std::vector<double> horizons() const;
};

/*! An object to predict, in the predictor's grid. */
struct PredictionObject
{
  std::vector<FootprintCell> cells;                         //!< footprint at t = 0 (cells of the window)
  Eigen::Vector2d offset_m = Eigen::Vector2d::Zero();       //!< translation of the footprint at t = 0 [m]
  Eigen::Vector2d velocity_mps = Eigen::Vector2d::Zero();   //!< estimated velocity [m/s]
  //! The track's position/velocity covariance (tracked mode; zero for a footprint known exactly):
  //! the predicted position covariance at t is P_pp + t (P_pv + P_pv^T) + t^2 P_vv.
  Eigen::Matrix2d position_covariance_m2 = Eigen::Matrix2d::Zero();             //!< P_pp [m^2]
  Eigen::Matrix2d position_velocity_covariance_m2ps = Eigen::Matrix2d::Zero();  //!< P_pv = cov(p, v) [m^2/s]
  Eigen::Matrix2d velocity_covariance_m2ps2 = Eigen::Matrix2d::Zero();          //!< P_vv [m^2/s^2]
  //! Stop-and-go (tracked mode; a track seen to stop): the object alternates between walking at
  //! walk_velocity_mps and standing, leaving them at these rates [1/s]. Its prediction at t is a
  //! mixture of two: no stop (no start) by t, weight e^(-rate t), the constant velocity (standing)
  //! prediction; and the rest, shifted by walk_velocity_mps times its expected walking time within
  //! t given an event (walkingTime()), spread along it by that time's standard deviation, the
  //! track's terms above grown with the walking time instead of t. stop_rate_hz = 0: constant
  //! velocity_mps (the default).
  double stop_rate_hz = 0.0;
  double start_rate_hz = 0.0;
  bool walking_now = true;
  Eigen::Vector2d walk_velocity_mps = Eigen::Vector2d::Zero();
};

/*! Time spent walking within [0, t] by a two-state (walking, standing) Markov process. */
struct WalkingTime
{
  double mean_s = 0.0;
  double variance_s2 = 0.0;
};
/*! Closed form for stop and start rates [1/s], starting walking or standing, horizon t_s [s]. */
WalkingTime walkingTime(double stop_rate_hz, double start_rate_hz, bool walking_now, double t_s);

/*! The predicted probabilities of one object at one horizon, on a window of the grid. */
struct ObjectLayer
{
  int x0 = 0, y0 = 0;          //!< cell of the window's lower-left corner (may lie outside the grid)
  int width = 0, height = 0;   //!< window size [cells]
  std::vector<float> probabilities;  //!< row-major, width x height
  double mass() const;
  /*! Probability-weighted mean cell coordinate (cell centres at +0.5). */
  Eigen::Vector2d meanCell() const;
  Eigen::Matrix2d covarianceCells() const;
};

/*!
 * Occupancy prediction (project issue 6). Each object's footprint is shifted by v t / resolution
 * cells (any direction, sub-cell exact in the mean) and spread with a Gaussian of full 2x2
 * covariance Sigma(t) = P_pp + t (P_pv + P_vp) + t^2 P_vv + psd t^3 / 3 I (tracked; white
 * acceleration) or (growth t)^2 I (paper mode), so an object moving diagonally gets an elongated,
 * rotated footprint.
 *
 * The Gaussian is factorised along a sheared axis: a 1D Gaussian over the rows (the marginal,
 * variance Sigma_yy) times, in each row, a 1D Gaussian over the columns (the conditional, variance
 * Sigma_xx - Sigma_xy^2 / Sigma_yy) centred at a point that moves Sigma_xy / Sigma_yy cells per row.
 * Each 1D factor is cut at kernel_radius_sigmas (every cell within that many standard deviations
 * of its centre, on a window symmetric about the nearest cell) and renormalised, so the kernel's
 * mass is exactly the footprint's; its discrete mean is corrected to the continuous centre
 * (exponential tilt of the window from its cumulants), so the shift is sub-cell exact.
 *
 * While the Gaussian is narrow, the footprint is bilinearly splatted at its shifted position and
 * convolved with the kernel centred on a cell (symmetric: the mean stays exact). Once the
 * Gaussian is at least twice as wide as the footprint in every direction (Sigma - 4 C_f positive
 * semi-definite), the footprint is moment-matched (its mass at its mean, its covariance C_f added)
 * and the Gaussian is evaluated directly, row by row, only on the cells where it reaches
 * min_cell_probability (exp of a quadratic along a row is a geometric-like sequence: two
 * multiplications per four cells); it is also moment-matched once the Gaussian is five times as
 * wide as the footprint in one direction (a stop-and-go walker spread along its path), where a
 * dense kernel over the elongated box would cost more than everything else. Objects combine by
 * probabilistic OR (a buffer only where their rows overlap) and then with the static layer,
 * 1 - (1 - Ps)(1 - Pd), quantized to Table 1 bands in the same pass; so do a stop-and-go
 * object's two hypotheses, weighted (their sum, which predictObject() gives, is at most
 * w_1 p_1 w_2 p_2 more where they overlap). An object's probability on static obstacles
 * (blocked_static_probability) is moved onto its other cells first.
 */
class OccupancyPredictor
{
public:
  /*! @throw std::invalid_argument on invalid params or geometry. */
  OccupancyPredictor(const GridGeometry& geometry, const OccupancyPredictorParams& params);

  const GridGeometry& geometry() const { return geometry_; }
  const OccupancyPredictorParams& params() const { return params_; }
  const std::vector<double>& horizons() const { return horizons_; }

  /*! Velocity used for the prediction: paper mode's, zero for standing objects, else the estimate. */
  Eigen::Vector2d effectiveVelocity(const PredictionObject& object) const;
  /*! Mean shift of the object's footprint at horizon t_s [m] (offset_m included; a stop-and-go
   * object's: the mixture's). */
  Eigen::Vector2d meanShift(const PredictionObject& object, double t_s) const;
  /*! Spread covariance at horizon t_s [cells^2], full 2x2 (symmetric, positive semi-definite; a
   * stop-and-go object's: the mixture's about meanShift()). */
  Eigen::Matrix2d spreadCovarianceCells(const PredictionObject& object, double t_s) const;

  /*! The object's predicted probabilities at t_s, unclipped (may extend past the grid). */
  ObjectLayer predictObject(const PredictionObject& object, double t_s) const;

  /*!
   * All horizons: bands[k] is the Table 1 layer of horizons()[k], row-major, geometry().size().
   * @param static_probabilities P_s per cell (NaN = unknown), size geometry().size().
   * @return "" or why the input was rejected (bands left empty).
   */
  std::string predict(const std::vector<float>& static_probabilities, const std::vector<PredictionObject>& objects,
                      std::vector<std::vector<int8_t>>& bands);

  ~OccupancyPredictor();
  OccupancyPredictor(const OccupancyPredictor&) = delete;
  OccupancyPredictor& operator=(const OccupancyPredictor&) = delete;

private:
  struct Workspace;  //!< per-object plans and scratch buffers, reused across calls
  struct MotionComponent
  {
    double weight = 1.0;
    Eigen::Vector2d shift_m = Eigen::Vector2d::Zero();           //!< offset_m included
    Eigen::Matrix2d covariance_m2 = Eigen::Matrix2d::Zero();     //!< spread [m^2]
  };
  /*! The object's motion at t: one component, or a stop-and-go object's two; returns how many. */
  int motionComponents(const PredictionObject& object, double t_s, MotionComponent out[2]) const;

  GridGeometry geometry_;
  OccupancyPredictorParams params_;
  ProbabilityBands bands_;
  std::vector<double> horizons_;
  std::unique_ptr<Workspace> ws_;
};

}  // namespace v2x_perception
