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
#include "v2x_perception/core/object_tracker.hpp"
#include "v2x_perception/core/occupancy_predictor.hpp"
#include "v2x_perception/core/v2x_object_fusion.hpp"

namespace v2x_perception
{
struct OccupancyPredictionPipelineParams
{
  ObjectExtractorParams extractor;
  ObjectTrackerParams tracker;
  OccupancyPredictorParams predictor;
  V2XObjectFusionParams fusion;
  //! Grid time between two updates [s]: the first grid of each period (k update_period_s <= stamp <
  //! (k + 1) update_period_s) is used, the others are skipped; 0 = every grid.
  double update_period_s = 0.2;

  /*! "" if every part is valid, else the first reason. */
  std::string validate() const;
};

/*!
 * The chain of the occupancy prediction (issues 6, 15), ROS-free: dynamic grid -> objects
 * (ObjectExtractor) -> tracks (ObjectTracker) -> with the V2X objects (V2XObjectFusion) ->
 * occupancy at every horizon (OccupancyPredictor). OccupancyPredictionRos only translates
 * messages and tf into these calls.
 *
 * Time is the grids' stamps. The first grid of each update_period_s of grid time is used (on a
 * fixed lattice of stamps, so that two pipelines fed the same grids update at the same stamps),
 * the others are skipped; a grid older than the last update resets the tracks and the V2X objects
 * (a replayed bag). V2X reports
 * with news give an update of their own at their stamp (updateFromV2X()), with the lidar tracks
 * moved there by the tracker's motion model.
 */
class OccupancyPredictionPipeline
{
public:
  /*! One update's objects, what the outputs are made of. */
  struct Update
  {
    double stamp_s = 0.0;
    bool from_grid = false;           //!< a grid update (else a V2X update: the tracks are predictions)
    std::vector<Track> lidar_tracks;  //!< the tracker's tracks (moved to stamp_s in a V2X update)
    std::vector<FusedObject> fused;   //!< one per lidar track and per V2X-only object
    std::vector<bool> moving;         //!< per fused object: predicted to move
  };

  /*! @throw std::invalid_argument if the params do not validate (the reason in the message). */
  explicit OccupancyPredictionPipeline(const OccupancyPredictionPipelineParams& params);
  ~OccupancyPredictionPipeline();

  /*! New parameters from the next update on; tracks and V2X objects are kept.
   * @throw std::invalid_argument if invalid (nothing changed). */
  void setParams(const OccupancyPredictionPipelineParams& params);
  const OccupancyPredictionPipelineParams& params() const { return params_; }

  /*! False if a grid at stamp_s would be skipped (in the period of the last update, or within half
   * a period of it). */
  bool due(double stamp_s) const;
  /*! True if a grid at stamp_s is older than the last update (updateFromGrid() then resets). */
  bool timeWentBack(double stamp_s) const { return stamp_s < last_update_s_; }
  /*! True if a grid of geometry g rebuilds the predictors (the first one or a new geometry). */
  bool geometryChanges(const GridGeometry& g) const;

  /*!
   * A dynamic grid (Table 1 bands, row-major, g.size() values): extraction, tracking and fusion.
   * @param sensor_m the lidar's position in the grid frame, if known.
   * @return false (nothing done) if the grid is not due().
   */
  bool updateFromGrid(double stamp_s, const GridGeometry& g, const std::vector<int8_t>& bands,
                      const Eigen::Vector2d* sensor_m);
  /*!
   * V2X reports in the grid frame. When `update` and some report is news and a grid update was
   * made before, an update at the list's stamp (at least 1 us after the last one: one stamp,
   * one output) follows.
   * @return true if that update was made.
   */
  bool updateFromV2X(const std::vector<V2XObjectInput>& reports, double stamp_s, bool update);

  /*! The last update (grid or V2X); meaningful once hasUpdate(). */
  const Update& last() const { return last_; }
  bool hasUpdate() const { return last_update_s_ > -1e299; }

  /*! The occupancy of the last update's confirmed objects at every horizon on the static layer
   * (P_s per cell, NaN unknown): OccupancyPredictor::predict(). */
  std::string predict(const std::vector<float>& static_probabilities, std::vector<std::vector<int8_t>>& bands);
  /*! The V2X-only objects alone at horizon 0, over free space (the `v2x_grid` layer). */
  std::string predictV2XLayer(std::vector<int8_t>& bands);

  /*! Forget the tracks and the V2X objects. */
  void reset();
  /*! Forget the V2X objects (the grid frame changed: they were held in the old one). */
  void resetV2X() { fusion_.reset(); }

  const OccupancyPredictor* predictor() const { return predictor_.get(); }
  std::vector<double> horizons() const { return params_.predictor.horizons(); }

private:
  void buildPredictors(const GridGeometry& g);
  void fuseAt(double stamp_s, bool from_grid, std::vector<Track> lidar_tracks);

  OccupancyPredictionPipelineParams params_;
  ObjectExtractor extractor_;
  ObjectTracker tracker_;
  V2XObjectFusion fusion_;
  std::unique_ptr<OccupancyPredictor> predictor_, v2x_layer_predictor_;
  std::vector<float> dynamic_p_, free_p_;
  std::vector<std::vector<int8_t>> v2x_layers_;
  double last_update_s_ = -1e300;  //!< stamp of the last grid update (the tracker's time)
  double last_output_s_ = -1e300;  //!< stamp of the last update (grid or V2X)
  Update last_;
};

}  // namespace v2x_perception
