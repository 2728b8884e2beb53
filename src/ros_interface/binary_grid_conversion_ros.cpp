#include "v2x_perception/ros_interface/binary_grid_conversion_ros.hpp"

// STL
#include <stdexcept>
#include <string>

// v2x_perception
#include "v2x_perception/ros_interface/conversions.hpp"

namespace v2x_perception
{
namespace
{
InputDiagnostics::Thresholds mapDiagnosticDefaults()
{
  InputDiagnostics::Thresholds t;
  t.max_processing_ms = 1000.0;  // a 4000 x 4000 map takes about 300 ms; Gmapping sends one every few s
  return t;                      // maps come when Gmapping has one: no input is no error
}
}  // namespace

BinaryGridConversionRos::BinaryGridConversionRos(ros::NodeHandle nh, ros::NodeHandle pnh)
  : diagnostics_(nh, pnh, "map", mapDiagnosticDefaults())
{
  BinaryGridParams p;
  const std::string encoding = pnh.param<std::string>("encoding", "ternary");
  if (encoding == "ternary")
    p.encoding = BinaryGridEncoding::kTernary;
  else if (encoding == "paper")
    p.encoding = BinaryGridEncoding::kPaper;
  else
    throw std::invalid_argument("binary_grid_conversion: ~encoding must be 'ternary' (100/0/-1) or 'paper' "
                                "(100/-1), got '" + encoding + "'");
  p.occupied_probability = pnh.param("occupied_probability", p.occupied_probability);
  p.free_probability = pnh.param("free_probability", p.free_probability);
  p.min_probability = pnh.param("min_probability", p.min_probability);
  p.max_probability = pnh.param("max_probability", p.max_probability);
  p.spatial_sigma_m = pnh.param("spatial_sigma_m", p.spatial_sigma_m);
  p.free_as_unknown = pnh.param("free_as_unknown", p.free_as_unknown);
  publish_percent_ = pnh.param("publish_percent", false);
  p.compute_percent = publish_percent_;
  converter_ = std::make_unique<BinaryGridConverter>(p);

  bands_pub_ = nh.advertise<nav_msgs::OccupancyGrid>("prob_map", 1, true);
  if (publish_percent_)
    percent_pub_ = nh.advertise<nav_msgs::OccupancyGrid>("prob_map_percent", 1, true);
  sub_ = nh.subscribe("map", 2, &BinaryGridConversionRos::mapCallback, this);
}

void BinaryGridConversionRos::mapCallback(const nav_msgs::OccupancyGrid::ConstPtr& msg)
{
  diagnostics_.received();
  GridGeometry g;
  std::string err = fromMapMetaData(*msg, g);
  if (err.empty())
    err = converter_->validate(g, msg->data.data(), msg->data.size());
  if (!err.empty())
  {
    diagnostics_.rejected(err);
    ROS_ERROR_THROTTLE(5.0, "binary_grid_conversion: rejecting map (frame '%s', stamp %.3f): %s",
                       msg->header.frame_id.c_str(), msg->header.stamp.toSec(), err.c_str());
    return;
  }
  const ros::WallTime t0 = ros::WallTime::now();
  converter_->update(g, msg->data.data(), msg->data.size());

  auto publish = [&](ros::Publisher& pub, const std::vector<int8_t>& data) {
    nav_msgs::OccupancyGridPtr out(new nav_msgs::OccupancyGrid);
    out->header = msg->header;
    out->info = msg->info;
    out->data = data;
    pub.publish(out);
  };
  publish(bands_pub_, converter_->bands());
  if (publish_percent_)
    publish(percent_pub_, converter_->percent());
  diagnostics_.published();
  diagnostics_.processed((ros::WallTime::now() - t0).toSec());
}

}  // namespace v2x_perception
