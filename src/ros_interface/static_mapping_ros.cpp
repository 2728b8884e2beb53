#include "v2x_perception/ros_interface/static_mapping_ros.hpp"

// STL
#include <map>
#include <utility>

// ROS
#include <nav_msgs/OccupancyGrid.h>
#include <pcl/io/pcd_io.h>
#include <pcl_conversions/pcl_conversions.h>
#include <visualization_msgs/MarkerArray.h>

// v2x_perception
#include "v2x_perception/core/probability_bands.hpp"
#include "v2x_perception/ros_interface/conversions.hpp"
#include "v2x_perception/ros_interface/tf_lookup.hpp"

namespace v2x_perception
{
namespace
{
std::string stem(const std::string& path)
{
  const size_t dot = path.find_last_of('.');
  const size_t slash = path.find_last_of('/');
  return (dot == std::string::npos || (slash != std::string::npos && dot < slash)) ? path : path.substr(0, dot);
}
}  // namespace

StaticMappingRos::StaticMappingRos(ros::NodeHandle nh, ros::NodeHandle pnh)
  : tf_buffer_(ros::Duration(30.0)), tf_listener_(tf_buffer_, nh, true, ros::TransportHints().tcpNoDelay())
{
  map_frame_ = pnh.param<std::string>("map_frame", "map");
  tf_timeout_s_ = pnh.param("tf_timeout_s", 0.1);
  tf_tolerance_s_ = pnh.param("tf_tolerance_s", 0.01);
  publish_period_ = ros::Duration(std::max(0.0, pnh.param("publish_period_s", 1.0)));

  StaticMapperParams p;
  p.resolution_m = pnh.param("resolution_m", p.resolution_m);
  p.max_range_m = pnh.param("max_range_m", p.max_range_m);
  p.hit_probability = pnh.param("hit_probability", p.hit_probability);
  p.miss_probability = pnh.param("miss_probability", p.miss_probability);
  p.clamping_min_probability = pnh.param("clamping_min_probability", p.clamping_min_probability);
  p.clamping_max_probability = pnh.param("clamping_max_probability", p.clamping_max_probability);
  p.occupied_threshold = pnh.param("occupied_threshold", p.occupied_threshold);
  p.projection_min_z_m = pnh.param("projection_min_z_m", p.projection_min_z_m);
  p.projection_max_z_m = pnh.param("projection_max_z_m", p.projection_max_z_m);
  p.cloud_map_leaf_m = pnh.param("cloud_map_leaf_m", p.cloud_map_leaf_m);
  mapper_ = std::make_unique<StaticMapper>(p);

  // Latched: rviz and the dynamic grid get the map whenever they connect.
  grid_pub_ = nh.advertise<nav_msgs::OccupancyGrid>("static_map", 1, true);
  voxels_pub_ = nh.advertise<visualization_msgs::MarkerArray>("occupied_voxels", 1, true);
  cloud_pub_ = nh.advertise<sensor_msgs::PointCloud2>("map_cloud", 1, true);
  save_srv_ = pnh.advertiseService("save_map", &StaticMappingRos::saveMap, this);
  load_srv_ = pnh.advertiseService("load_map", &StaticMappingRos::loadMap, this);

  const std::string map_file = pnh.param<std::string>("map_file", "");
  if (!map_file.empty())
  {
    const std::string error = mapper_->load(map_file);
    if (!error.empty())
      throw std::runtime_error("static_mapping: " + error);
    ROS_INFO("static_mapping: loaded %s (%zu nodes)", map_file.c_str(), mapper_->tree().size());
    publish(ros::Time::now());
  }
  sub_ = nh.subscribe("points", 2, &StaticMappingRos::cloudCallback, this);
  ROS_INFO("static_mapping: octree at %.3f m in '%s', rays cut at %.1f m", p.resolution_m, map_frame_.c_str(),
           p.max_range_m);
}

void StaticMappingRos::cloudCallback(const sensor_msgs::PointCloud2::ConstPtr& msg)
{
  geometry_msgs::TransformStamped t;
  if (!cloudToTarget(*msg, tf_buffer_, map_frame_, tf_timeout_s_, tf_tolerance_s_, "static_mapping", t))
    return;
  const auto& tr = t.transform.translation;
  toPclCloud(*msg, t.transform, cloud_in_map_);
  mapper_->insert(cloud_in_map_, Eigen::Vector3f(tr.x, tr.y, tr.z));
  last_stamp_ = msg->header.stamp;
  if (publish_period_.isZero() || last_publish_.isZero() || msg->header.stamp >= last_publish_ + publish_period_ ||
      msg->header.stamp < last_publish_)
    publish(msg->header.stamp);
}

void StaticMappingRos::publish(const ros::Time& stamp)
{
  last_publish_ = stamp;
  nav_msgs::OccupancyGridPtr grid(new nav_msgs::OccupancyGrid);
  GridGeometry g;
  if (mapper_->project2D(g, grid->data))
  {
    grid->header.stamp = stamp;
    grid->header.frame_id = map_frame_;
    toMapMetaData(g, grid->info);
    grid->info.map_load_time = stamp;
    grid_pub_.publish(grid);
  }

  // One CUBE_LIST per (band, voxel size): pruned leaves are larger cubes.
  const ProbabilityBands bands;
  std::map<std::pair<int, float>, visualization_msgs::Marker> lists;
  for (const OccupiedVoxel& v : mapper_->occupiedVoxels())
  {
    const int8_t band = bands.quantize(v.probability);
    visualization_msgs::Marker& m = lists[{ band, v.size_m }];
    if (m.points.empty())
    {
      m.header.frame_id = map_frame_;
      m.header.stamp = stamp;
      m.ns = "band_" + std::to_string(band);
      m.type = visualization_msgs::Marker::CUBE_LIST;
      m.action = visualization_msgs::Marker::ADD;
      m.pose.orientation.w = 1.0;
      m.scale.x = m.scale.y = m.scale.z = v.size_m;
      const auto rgba = ProbabilityBands::costmapRgba(band);
      m.color.r = rgba[0] / 255.f;
      m.color.g = rgba[1] / 255.f;
      m.color.b = rgba[2] / 255.f;
      m.color.a = 1.f;
    }
    geometry_msgs::Point pt;
    pt.x = v.x;
    pt.y = v.y;
    pt.z = v.z;
    m.points.push_back(pt);
  }
  visualization_msgs::MarkerArrayPtr markers(new visualization_msgs::MarkerArray);
  visualization_msgs::Marker clear;
  clear.header.frame_id = map_frame_;
  clear.header.stamp = stamp;
  clear.action = visualization_msgs::Marker::DELETEALL;
  markers->markers.push_back(clear);
  int id = 0;
  for (auto& entry : lists)
  {
    entry.second.id = id++;
    markers->markers.push_back(std::move(entry.second));
  }
  voxels_pub_.publish(markers);

  sensor_msgs::PointCloud2Ptr cloud(new sensor_msgs::PointCloud2);
  pcl::toROSMsg(mapper_->cloudMap(), *cloud);
  cloud->header.stamp = stamp;
  cloud->header.frame_id = map_frame_;
  cloud_pub_.publish(cloud);
}

bool StaticMappingRos::saveMap(MapFile::Request& req, MapFile::Response& res)
{
  std::string error = mapper_->save(req.path);
  std::string written = req.path;
  if (error.empty())
  {
    GridGeometry g;
    std::vector<int8_t> cells;
    const std::string base = stem(req.path);
    if (mapper_->project2D(g, cells))
    {
      error = saveMapServerFiles(base + ".pgm", base + ".yaml", g, cells);
      written += ", " + base + ".pgm/.yaml";
    }
    if (error.empty() && !mapper_->cloudMap().empty())
    {
      if (pcl::io::savePCDFileBinary(base + ".pcd", mapper_->cloudMap()) != 0)
        error = "could not write " + base + ".pcd";
      written += ", " + base + ".pcd";
    }
  }
  res.success = error.empty();
  res.message = res.success ? "wrote " + written : error;
  if (res.success)
    ROS_INFO("static_mapping: %s", res.message.c_str());
  else
    ROS_ERROR("static_mapping: save failed: %s", res.message.c_str());
  return true;
}

bool StaticMappingRos::loadMap(MapFile::Request& req, MapFile::Response& res)
{
  const std::string error = mapper_->load(req.path);  // the current map stays if loading fails
  res.success = error.empty();
  res.message = res.success ? "loaded " + req.path + " (" + std::to_string(mapper_->tree().size()) + " nodes)" : error;
  if (res.success)
    publish(last_stamp_.isZero() ? ros::Time::now() : last_stamp_);
  else
    ROS_ERROR("static_mapping: load failed: %s", res.message.c_str());
  return true;
}

}  // namespace v2x_perception
