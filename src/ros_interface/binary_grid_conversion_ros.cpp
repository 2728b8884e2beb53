#include "v2x_perception/ros_interface/binary_grid_conversion_ros.hpp"

// STL
#include <stdexcept>
#include <string>

// v2x_perception
#include "v2x_perception/ros_interface/conversions.hpp"
#include "v2x_perception/ros_interface/grid_params.hpp"

namespace v2x_perception
{
namespace
{
BinaryGridParams conversionParams(const ros::NodeHandle& pnh, bool publish_percent)
{
  BinaryGridParams p;
  const std::string encoding = declared<std::string>(pnh, "encoding", "ternary");
  if (encoding == "ternary")
    p.encoding = BinaryGridEncoding::kTernary;
  else if (encoding == "paper")
    p.encoding = BinaryGridEncoding::kPaper;
  else
    throw std::invalid_argument("binary_grid_conversion: ~encoding must be 'ternary' (100/0/-1) or 'paper' "
                                "(100/-1), got '" + encoding + "'");
  p.occupied_probability = declared(pnh, "occupied_probability", p.occupied_probability);
  p.free_probability = declared(pnh, "free_probability", p.free_probability);
  p.min_probability = declared(pnh, "min_probability", p.min_probability);
  p.max_probability = declared(pnh, "max_probability", p.max_probability);
  p.spatial_sigma_m = declared(pnh, "spatial_sigma_m", p.spatial_sigma_m);
  p.free_as_unknown = declared(pnh, "free_as_unknown", p.free_as_unknown);
  p.compute_percent = publish_percent;
  return p;
}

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
  publish_percent_ = declared(pnh, "publish_percent", false);
  converter_ = std::make_unique<BinaryGridConverter>(conversionParams(pnh, publish_percent_));
  // The load-time reader on the new values; the next map is converted with them.
  reconfigure_ = std::make_unique<Reconfigurable<BinaryGridConversionConfig>>(
      pnh, "binary_grid_conversion", [this](const ros::NodeHandle& p, const BinaryGridConversionConfig&) {
        converter_->setParams(conversionParams(p, publish_percent_));
      });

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
