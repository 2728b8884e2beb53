#pragma once

// STL
#include <string>
#include <vector>

// Eigen
#include <Eigen/Core>

// v2x_perception
#include "v2x_perception/core/grid_geometry.hpp"

namespace v2x_perception
{
/*! One cell of an object's footprint: grid indices and its occupancy probability. */
struct FootprintCell
{
  int x = 0;                //!< cell column
  int y = 0;                //!< cell row
  float probability = 0.f;  //!< occupancy probability of the cell [p]
};

/*! A cluster of dynamic cells, seen in one grid. */
struct DetectedObject
{
  //! The object's centre [m], grid frame: of a round object completed from its arc (`completed`)
  //! the fitted disc's centre; of another small cluster with the sensor's position known, the
  //! cells' weighted centre moved 2 r / pi away from the sensor; else the cells' weighted centre.
  Eigen::Vector2d centroid_m = Eigen::Vector2d::Zero();
  Eigen::Matrix2d covariance_m2 = Eigen::Matrix2d::Identity();  //!< spread of the cells [m^2] (incl. cell extent)
  std::vector<FootprintCell> cells;                             //!< every cell of the cluster
  double mass = 0.0;                                            //!< sum of the cell probabilities [cells]
  //! The whole object's cells: the disc of `object_radius_m` about the centre (`completed`), else
  //! the cells.
  std::vector<FootprintCell> footprint;
  bool completed = false;  //!< the cells were taken for a round object's visible arc and completed
};

/*! Parameters of ObjectExtractor. validate() returns "" or a message naming the field. */
struct ObjectExtractorParams
{
  //! Cells with a dynamic probability at or above this form objects [p]; 0.4 = Table 1 band 70.
  double seed_probability = 0.4;
  //! Clusters with fewer cells are dropped (single-cell noise).
  int min_cells = 2;
  //! Neighbourhood of the connected components: 4 or 8.
  int connectivity = 8;
  //! Seed cells separated by up to this many empty cells belong to the same object: a lidar
  //! sees a pedestrian as an arc of single echoes, at 8 m 0.5 deg apart = 7 cm > one 5 cm cell.
  int max_gap_cells = 2;
  //! Complete round objects (pedestrians) from what a lidar sees of them, the near-side arc: a
  //! disc of this radius (the class-size prior) fitted to the cells [m]; 0 = off.
  double object_radius_m = 0.25;
  //! Only clusters whose cells lie within this factor times object_radius_m of their centroid
  //! are taken for round objects (larger ones, vehicles and walls, stay as seen).
  double max_fit_extent = 2.0;
  //! Clusters with fewer cells are not completed (too few to tell the arc's side).
  int min_fit_cells = 6;
  //! A fit whose cells lie farther from the circle than this (weighted RMS) is no round object's
  //! arc, and one whose other side fits nearly as well is not told apart: both stay as seen [m].
  double max_fit_rms_m = 0.04;

  std::string validate() const;
};

/*!
 * Clusters the dynamic layer into objects with OpenCV connected components, over the bounding box
 * of the seed cells only (a dynamic layer is mostly empty).
 *
 * A lidar sees the near side of a pedestrian: an arc whose centroid sits about 2 r / pi toward
 * the sensor, and 10-20 cells of a disc of about 80. Clusters small enough to be one round object
 * are completed: a disc of radius object_radius_m is fitted to the cells (weighted least squares
 * on |q - c| - r, Gauss-Newton from both sides of the arc, the better fit kept: the arc's hollow
 * side; kept only if its RMS is within max_fit_rms_m and the other side fits at least twice
 * worse), and the disc's cells are the object's footprint. With the sensor's position the side
 * is known: the fit starts behind the cells and must end there; a cluster that is no arc keeps its
 * cells, but its centre is put 2 r / pi behind them all the same (no jump between updates). Completed clusters whose centres lie
 * closer than object_radius_m (one pedestrian's arc broken by a gap) are merged and fitted again.
 */
class ObjectExtractor
{
public:
  /*! @throw std::invalid_argument if the params do not validate. */
  explicit ObjectExtractor(const ObjectExtractorParams& params);

  /*!
   * @param geometry grid of `probabilities`.
   * @param probabilities dynamic occupancy per cell, row-major (size geometry.size()); NaN = unknown.
   * @param sensor_m the lidar's position in the grid frame, if known: the hidden half of a round
   *        object lies away from it.
   * @return the objects, in order of their first cell (row-major).
   */
  std::vector<DetectedObject> extract(const GridGeometry& geometry, const std::vector<float>& probabilities,
                                      const Eigen::Vector2d* sensor_m = nullptr) const;

  const ObjectExtractorParams& params() const { return params_; }

private:
  /*! Fits the disc to `o` (centroid and covariance already computed) if it can be one round
   * object: centroid_m, footprint and completed set; false (footprint = cells) otherwise. */
  bool complete(const GridGeometry& geometry, DetectedObject& o, const Eigen::Vector2d* sensor_m) const;

  ObjectExtractorParams params_;
};

}  // namespace v2x_perception
