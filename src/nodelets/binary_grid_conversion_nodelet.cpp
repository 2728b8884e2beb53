// ROS
#include <nodelet/nodelet.h>
#include <pluginlib/class_list_macros.hpp>

// STL
#include <memory>

#include "v2x_perception/ros_interface/binary_grid_conversion_ros.hpp"

namespace v2x_perception
{
class BinaryGridConversionNodelet : public nodelet::Nodelet
{
  void onInit() override
  {
    impl_ = std::make_unique<BinaryGridConversionRos>(getNodeHandle(), getPrivateNodeHandle());
  }
  std::unique_ptr<BinaryGridConversionRos> impl_;
};

}  // namespace v2x_perception

PLUGINLIB_EXPORT_CLASS(v2x_perception::BinaryGridConversionNodelet, nodelet::Nodelet)
