// Every nodelet of the package (registered in nodelet_plugins.xml): onInit() + export, nothing else.

// ROS
#include <pluginlib/class_list_macros.hpp>

#include "v2x_perception/ros_interface/binary_grid_conversion_ros.hpp"
#include "v2x_perception/ros_interface/dynamic_grid_ros.hpp"
#include "v2x_perception/ros_interface/occupancy_bands_ros.hpp"
#include "v2x_perception/ros_interface/occupancy_prediction_ros.hpp"
#include "v2x_perception/ros_interface/point_cloud_grid_ros.hpp"
#include "v2x_perception/ros_interface/static_mapping_ros.hpp"
#include "v2x_perception/ros_interface/wrapper_nodelet.hpp"

namespace v2x_perception
{
using DynamicGridNodelet = WrapperNodelet<DynamicGridRos>;
using BinaryGridConversionNodelet = WrapperNodelet<BinaryGridConversionRos>;
using OccupancyPredictionNodelet = WrapperNodelet<OccupancyPredictionRos>;
using OccupancyBandsNodelet = WrapperNodelet<OccupancyBandsRos>;
using PointCloudGridNodelet = WrapperNodelet<PointCloudGridRos>;
using StaticMappingNodelet = WrapperNodelet<StaticMappingRos>;
}  // namespace v2x_perception

PLUGINLIB_EXPORT_CLASS(v2x_perception::DynamicGridNodelet, nodelet::Nodelet)
PLUGINLIB_EXPORT_CLASS(v2x_perception::BinaryGridConversionNodelet, nodelet::Nodelet)
PLUGINLIB_EXPORT_CLASS(v2x_perception::OccupancyPredictionNodelet, nodelet::Nodelet)
PLUGINLIB_EXPORT_CLASS(v2x_perception::OccupancyBandsNodelet, nodelet::Nodelet)
PLUGINLIB_EXPORT_CLASS(v2x_perception::PointCloudGridNodelet, nodelet::Nodelet)
PLUGINLIB_EXPORT_CLASS(v2x_perception::StaticMappingNodelet, nodelet::Nodelet)
