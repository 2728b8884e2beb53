#pragma once

// STL
#include <functional>
#include <stdexcept>
#include <string>

// ROS
#include <dynamic_reconfigure/server.h>
#include <ros/ros.h>

namespace v2x_perception
{
/*!
 * A dynamic_reconfigure server with all-or-nothing semantics, the same for every nodelet: the new
 * values are put on the parameter server, `apply` reads them with the nodelet's load-time readers
 * and applies them, or throws std::invalid_argument to refuse; then the previous values are
 * restored (in the server's answer and on the parameter server) and the refusal is logged. Its
 * callbacks run on the queue of `pnh` (a nodelet's: between its other callbacks). Construct it
 * before subscribing to any input: the server's first call, from the constructor, only records
 * the values the nodelet loaded (nothing is rebuilt while a callback may run).
 */
template <class Config>
class Reconfigurable
{
public:
  using Apply = std::function<void(const ros::NodeHandle& pnh, const Config& config)>;

  Reconfigurable(const ros::NodeHandle& pnh, const std::string& who, Apply apply) : server_(pnh)
  {
    server_.setCallback([this, pnh, who, apply](Config& config, uint32_t) {
      if (first_)
      {
        first_ = false;
        applied_ = config;
        return;
      }
      config.__toServer__(pnh);
      try
      {
        apply(pnh, config);
        applied_ = config;
      }
      catch (const std::invalid_argument& e)
      {
        ROS_ERROR("%s: reconfiguration refused (%s); the previous parameters stay", who.c_str(), e.what());
        config = applied_;
        config.__toServer__(pnh);
      }
    });
  }

private:
  dynamic_reconfigure::Server<Config> server_;
  Config applied_;  //!< the values in use (the first callback, at construction, sets them)
  bool first_ = true;
};

}  // namespace v2x_perception
