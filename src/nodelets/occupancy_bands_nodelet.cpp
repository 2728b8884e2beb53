// ROS
#include <nodelet/nodelet.h>
#include <pluginlib/class_list_macros.hpp>

// STL
#include <memory>

#include "v2x_perception/ros_interface/occupancy_bands_ros.hpp"

namespace v2x_perception
{
class OccupancyBandsNodelet : public nodelet::Nodelet
{
  void onInit() override
  {
    impl_ = std::make_unique<OccupancyBandsRos>(getNodeHandle(), getPrivateNodeHandle());
  }
  std::unique_ptr<OccupancyBandsRos> impl_;
};

}  // namespace v2x_perception

PLUGINLIB_EXPORT_CLASS(v2x_perception::OccupancyBandsNodelet, nodelet::Nodelet)
