#pragma once

// STL
#include <memory>
#include <string>
#include <vector>

// ROS
#include <nav_msgs/OccupancyGrid.h>
#include <ros/ros.h>

// v2x_perception
#include "v2x_perception/core/object_extractor.hpp"
#include "v2x_perception/core/object_tracker.hpp"
#include "v2x_perception/core/occupancy_predictor.hpp"

namespace v2x_perception
{
/*!
 * Occupancy prediction (issue 6) on the DynamicGridNodelet's outputs.
 *
 * Subscribes `dynamic_grid` and `static_grid` (nav_msgs/OccupancyGrid in Table 1 bands); every
 * `~update_period_s` of grid time it extracts the dynamic objects, tracks them and predicts the
 * occupancy at `~horizon_step_s`, ..., `~horizon_max_s`. Publishes `tracked_objects`
 * (TrackedObjectArray), `tracked_objects_markers` (MarkerArray), `predicted_occupancy`
 * (PredictedOccupancy) and `predicted_grid` (the layer nearest `~display_horizon_s`).
 *
 * Band values are read back as the centre of their band (bandProbability()).
 */
class OccupancyPredictionRos
{
public:
  /*! @throw std::invalid_argument on an invalid parameter (its name in the message). */
  OccupancyPredictionRos(ros::NodeHandle nh, ros::NodeHandle private_nh);

  /*!
   * Representative probability of a Table 1 value: the centre of its band (20 -> 0.15,
   * 40 -> 0.3, 70 -> 0.575, 100 -> 0.875), 0 for free, NaN for unknown (-1) or any other value.
   */
  static float bandProbability(int8_t value);

private:
  void staticCallback(const nav_msgs::OccupancyGrid::ConstPtr& msg);
  void dynamicCallback(const nav_msgs::OccupancyGrid::ConstPtr& msg);
  void publishTracks(const std_msgs::Header& header, const std::vector<bool>& moving);

  ros::Subscriber dynamic_sub_, static_sub_;
  ros::Publisher tracks_pub_, markers_pub_, prediction_pub_, grid_pub_;

  ObjectExtractor extractor_;
  ObjectTracker tracker_;
  OccupancyPredictorParams predictor_params_;
  std::unique_ptr<OccupancyPredictor> predictor_;
  nav_msgs::OccupancyGrid::ConstPtr static_grid_;

  double update_period_s_ = 0.2;
  double display_horizon_s_ = 5.0;
  double last_update_s_ = -1e300;
  size_t display_index_ = 0;
  std::vector<float> dynamic_p_, static_p_;
  std::vector<std::vector<int8_t>> bands_;
};

}  // namespace v2x_perception
