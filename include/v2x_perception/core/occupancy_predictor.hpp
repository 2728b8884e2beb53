#pragma once

// STL
#include <cstdint>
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
  double prediction_acceleration_psd_m2ps3 = 1e-4;
  //! Tracked mode: slower objects are predicted to stand still [m/s] ...
  double min_speed_mps = 0.03;
  //! ... as are objects whose speed is below this many of its standard deviations.
  double standing_speed_sigmas = 2.0;
  //! Paper mode: the known speed [m/s] and direction [rad, ccw from x] of every object.
  double paper_speed_mps = 0.1;
  double paper_heading_rad = 1.5707963267948966;
  //! Paper mode: isotropic spread standard deviation grows by this per second [m/s].
  double paper_spread_growth_mps = 0.005;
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
  Eigen::Matrix2d velocity_covariance_m2ps2 = Eigen::Matrix2d::Zero();  //!< its covariance [m^2/s^2]
};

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
 * cells (any direction; bilinear splatting, sub-cell exact in the mean) and spread with a
 * Gaussian of covariance Sigma_v t^2 + psd t^3 / 3 I (tracked) or (growth t)^2 I (paper mode).
 * The Gaussian is applied as two separable 1D passes scattered from the small footprint window,
 * so the cost is per object, never per grid; once the Gaussian is more than twice as wide as the
 * footprint, the footprint is moment-matched (mass at its mean, its covariance added) and the
 * layer is an outer product of two 1D Gaussians. Only the diagonal of the covariance is used
 * (axis-aligned spread): the cross-covariance is dropped. Per object the probability mass is
 * preserved exactly (normalised kernels); objects combine by probabilistic OR and then with the
 * static layer, 1 - (1 - Ps)(1 - Pd), quantized with ProbabilityBands.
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
  /*! Spread covariance at horizon t_s [cells^2] (diagonal used). */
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

private:
  //! min_keep > 0: contributions below it are cut (banded output); 0: complete, mass-exact layer.
  void predictInto(const PredictionObject& object, double t_s, float min_keep, ObjectLayer& out,
                   std::vector<float>& scratch) const;

  GridGeometry geometry_;
  OccupancyPredictorParams params_;
  ProbabilityBands bands_;
  std::vector<double> horizons_;
  // scratch, reused across calls
  std::vector<float> not_dynamic_;  //!< per cell, product of (1 - p) of the objects (1 = untouched)
  std::vector<int8_t> static_bands_;
  std::vector<ObjectLayer> layers_;
  std::vector<float> scratch_;
};

}  // namespace v2x_perception
