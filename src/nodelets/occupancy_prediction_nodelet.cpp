// ROS
#include <nodelet/nodelet.h>
#include <pluginlib/class_list_macros.hpp>

// STL
#include <memory>

#include "v2x_perception/ros_interface/occupancy_prediction_ros.hpp"

namespace v2x_perception
{
class OccupancyPredictionNodelet : public nodelet::Nodelet
{
  void onInit() override
  {
    impl_ = std::make_unique<OccupancyPredictionRos>(getNodeHandle(), getPrivateNodeHandle());
  }
  std::unique_ptr<OccupancyPredictionRos> impl_;
};

}  // namespace v2x_perception

PLUGINLIB_EXPORT_CLASS(v2x_perception::OccupancyPredictionNodelet, nodelet::Nodelet)
