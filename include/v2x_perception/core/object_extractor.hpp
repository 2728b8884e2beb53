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
  Eigen::Vector2d centroid_m = Eigen::Vector2d::Zero();         //!< probability-weighted centre [m], grid frame
  Eigen::Matrix2d covariance_m2 = Eigen::Matrix2d::Identity();  //!< spread of the cells [m^2] (incl. cell extent)
  std::vector<FootprintCell> cells;                             //!< every cell of the cluster
  double mass = 0.0;                                            //!< sum of the cell probabilities [cells]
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

  std::string validate() const;
};

/*!
 * Clusters the dynamic layer into objects with OpenCV connected components, over the bounding box
 * of the seed cells only (a dynamic layer is mostly empty).
 */
class ObjectExtractor
{
public:
  /*! @throw std::invalid_argument if the params do not validate. */
  explicit ObjectExtractor(const ObjectExtractorParams& params);

  /*!
   * @param geometry grid of `probabilities`.
   * @param probabilities dynamic occupancy per cell, row-major (size geometry.size()); NaN = unknown.
   * @return the objects, in order of their first cell (row-major).
   */
  std::vector<DetectedObject> extract(const GridGeometry& geometry, const std::vector<float>& probabilities) const;

  const ObjectExtractorParams& params() const { return params_; }

private:
  ObjectExtractorParams params_;
};

}  // namespace v2x_perception
