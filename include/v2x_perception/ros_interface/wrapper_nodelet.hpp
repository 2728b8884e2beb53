#pragma once

// STL
#include <memory>

// ROS
#include <nodelet/nodelet.h>

namespace v2x_perception
{
/*!
 * The package's nodelets are all the same thin shell: onInit() builds one ROS class from the
 * nodelet's node handles and keeps it alive. The ROS class does everything else.
 */
template <class RosClass>
class WrapperNodelet : public nodelet::Nodelet
{
  void onInit() override
  {
    impl_ = std::make_unique<RosClass>(getNodeHandle(), getPrivateNodeHandle());
  }
  std::unique_ptr<RosClass> impl_;
};

}  // namespace v2x_perception
