#pragma once

// STL
#include <cstdint>
#include <string>
#include <vector>

// v2x_perception
#include "v2x_perception/core/grid_geometry.hpp"
#include "v2x_perception/core/probability_bands.hpp"

namespace v2x_perception
{
/*! How a binary (Gmapping-style) grid encodes its cells. */
enum class BinaryGridEncoding
{
  kTernary,  //!< 100 occupied, 0 free, -1 unknown (slam_gmapping: 100 above occ_thresh 0.25)
  kPaper     //!< 100 occupied, -1 not occupied (the paper's setup): free and unknown not told apart
};

/*!
 * Parameters of the binary-grid conversion. validate() returns "" or a message naming the field.
 */
struct BinaryGridParams
{
  BinaryGridEncoding encoding = BinaryGridEncoding::kTernary;
  //! Inverse measurement model of one map: P(occupied | cell is 100) [p]. One map at 0.8 puts
  //! walls in band 100 at once; a cell that Gmapping moves away falls back within a few maps.
  double occupied_probability = 0.8;
  //! P(occupied | cell is 0) [p] (kPaper: a -1 on a cell that was ever 100).
  double free_probability = 0.05;
  //! Clamping of the per-cell estimate [p], so that evidence can still change.
  double min_probability = 0.02;
  double max_probability = 0.98;
  //! Standard deviation of the spatial kernel [m]: stands for pose and sensor uncertainty. Each
  //! cell's probability is spread as P(n) * exp(-d^2 / (2 sigma^2)) to its neighbours (max over
  //! sources; the kernel is truncated where it falls below the 0.1 band edge). 0 disables
  //! spreading. The default (1.25 cells at 0.05 m) gives an isolated
  //! detection the paper's rings: 100 at the cell, then 70, 40 and 20 outward.
  double spatial_sigma_m = 0.0625;
  //! Export free cells as -1, as Table 1 prints them.
  bool free_as_unknown = false;
  //! Also keep percent() up to date (one exp() per known cell per update).
  bool compute_percent = false;

  std::string validate() const;
};

/*!
 * Turns a stream of binary occupancy grids (Gmapping's `map`) into the paper's probabilistic
 * grid.
 *
 * Temporal evidence: a binary Bayes filter per cell in log-odds; every map is one observation
 * (100 -> occupied_probability, 0 -> free_probability, -1 -> none), clamped.
 * Spatial uncertainty: a max-product Gaussian kernel. exp(-(dx^2 + dy^2) / 2s^2) factors into
 * exp(-dx^2 / 2s^2) exp(-dy^2 / 2s^2), so the max over the kernel is taken as two 1D passes:
 * O(cells x kernel width), only over the rows and columns that hold evidence above 0.1 / peak.
 * Geometry changes (growth, origin shift, new resolution) carry the evidence over by world
 * coordinates: each new cell takes the old cell that contains its centre (nearest-neighbour
 * resampling when the resolution changes); cells outside the old grid start unknown.
 */
class BinaryGridConverter
{
public:
  explicit BinaryGridConverter(const BinaryGridParams& params);
  /*!
   * New model parameters for the next maps (run-time tuning); the evidence is kept.
   * @throws std::invalid_argument if they are invalid or change encoding, free_as_unknown or
   *         compute_percent: nothing changes then.
   */
  void setParams(const BinaryGridParams& params);

  /*!
   * Checks a grid: consistent size, positive resolution, and only the values of the encoding.
   * @return "" or what is wrong (the first bad value, its index, how many there are).
   */
  std::string validate(const GridGeometry& geometry, const int8_t* data, size_t count) const;

  /*!
   * Integrates one binary grid (call validate() first; invalid input throws std::invalid_argument).
   * Afterwards bands() / percent() describe the grid in the new geometry.
   */
  void update(const GridGeometry& geometry, const int8_t* data, size_t count);

  const GridGeometry& geometry() const { return geometry_; }
  /*! Table 1 bands of the spread probability (-1 where there is no evidence). */
  const std::vector<int8_t>& bands() const { return bands_; }
  /*! The spread probability in percent 0..100 (-1 where there is no evidence); only kept
   *  with compute_percent. */
  const std::vector<int8_t>& percent() const { return percent_; }
  /*! Temporal (unspread) probability of a cell; NaN if it never had evidence. */
  float temporalProbability(size_t cell) const;
  size_t updates() const { return updates_; }

private:
  void carryOver(const GridGeometry& geometry);
  void spread();

  BinaryGridParams params_;
  ProbabilityBands bands_model_;
  float l_occ_, l_free_, l_min_, l_max_;
  GridGeometry geometry_;
  std::vector<float> logodds_;    //!< NaN = no evidence yet
  std::vector<float> row_pass_;   //!< scratch for the separable kernel
  std::vector<int8_t> bands_, percent_;
  size_t updates_ = 0;
};

}  // namespace v2x_perception
