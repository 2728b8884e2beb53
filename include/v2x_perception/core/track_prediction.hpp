#pragma once

// STL
#include <vector>

// v2x_perception
#include "v2x_perception/core/object_tracker.hpp"
#include "v2x_perception/core/occupancy_predictor.hpp"

namespace v2x_perception
{
/*!
 * The step from tracking to prediction: what the predictor needs of a lidar track. The velocity
 * and its covariance are the track's steady velocity where the filter agrees with it (seconds of
 * constant velocity: the line through the detections, not the filter's noisy estimate), else the
 * filter's, with its position-velocity covariance; a track seen to stop gets its stop-and-go
 * rates (walking now unless it stands still since its stop); the footprint is its last
 * detection's (the completed disc where there is one), offset to the filter's position.
 */
PredictionObject predictionObjectOf(const Track& track, const ObjectTracker& tracker, const OccupancyPredictor& predictor);

/*! predictionObjectOf() of every track, in order. */
std::vector<PredictionObject> predictionObjectsOf(const std::vector<Track>& tracks, const ObjectTracker& tracker,
                                                 const OccupancyPredictor& predictor);

}  // namespace v2x_perception
