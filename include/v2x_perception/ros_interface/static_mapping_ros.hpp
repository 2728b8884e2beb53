#pragma once

// STL
#include <memory>
#include <string>

// ROS
#include <ros/ros.h>
#include <sensor_msgs/PointCloud2.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>

// v2x_perception
#include "v2x_perception/MapFile.h"
#include "v2x_perception/core/static_mapper.hpp"

namespace v2x_perception
{
/*!
 * ROS side of the static environment map (OctoMap): subscribes depth `points`, inserts them from
 * the sensor pose in tf, publishes `static_map`, `occupied_voxels` and `map_cloud`, and saves or
 * loads the map through `~save_map` / `~load_map`. See README.
 */
class StaticMappingRos
{
public:
  StaticMappingRos(ros::NodeHandle nh, ros::NodeHandle private_nh);

private:
  void cloudCallback(const sensor_msgs::PointCloud2::ConstPtr& msg);
  bool saveMap(MapFile::Request& req, MapFile::Response& res);
  bool loadMap(MapFile::Request& req, MapFile::Response& res);
  void publish(const ros::Time& stamp);

  std::string map_frame_;
  double tf_timeout_s_ = 0.1;
  double tf_tolerance_s_ = 0.01;
  ros::Duration publish_period_;
  ros::Time last_publish_;
  ros::Time last_stamp_;

  tf2_ros::Buffer tf_buffer_;
  tf2_ros::TransformListener tf_listener_;
  ros::Subscriber sub_;
  ros::Publisher grid_pub_, voxels_pub_, cloud_pub_;
  ros::ServiceServer save_srv_, load_srv_;
  std::unique_ptr<StaticMapper> mapper_;
  StaticMapper::Cloud cloud_in_map_;
};

}  // namespace v2x_perception
