// ROS
#include <nodelet/nodelet.h>
#include <pluginlib/class_list_macros.hpp>

// STL
#include <memory>

#include "v2x_perception/ros_interface/dynamic_grid_ros.hpp"

namespace v2x_perception
{
class DynamicGridNodelet : public nodelet::Nodelet
{
  void onInit() override
  {
    impl_ = std::make_unique<DynamicGridRos>(getNodeHandle(), getPrivateNodeHandle());
  }
  std::unique_ptr<DynamicGridRos> impl_;
};

}  // namespace v2x_perception

PLUGINLIB_EXPORT_CLASS(v2x_perception::DynamicGridNodelet, nodelet::Nodelet)
