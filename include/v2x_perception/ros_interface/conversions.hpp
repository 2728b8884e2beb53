#pragma once

// STL
#include <string>
#include <vector>

// ROS
#include <geometry_msgs/Transform.h>
#include <nav_msgs/OccupancyGrid.h>
#include <sensor_msgs/LaserScan.h>
#include <sensor_msgs/PointCloud2.h>
#include <std_msgs/Header.h>
#include <visualization_msgs/MarkerArray.h>

// PCL
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

// v2x_perception
#include "v2x_perception/core/grid_geometry.hpp"
#include "v2x_perception/core/object_tracker.hpp"
#include "v2x_perception/core/scan_integrator.hpp"
#include "v2x_perception/core/v2x_object_fusion.hpp"
#include "v2x_perception/TrackedObject.h"

namespace v2x_perception
{
/*! A LaserScan as the core sees it (no copy: points into msg.ranges). */
LaserScanView toScanView(const sensor_msgs::LaserScan& msg);

/*!
 * The planar pose of a laser frame in the grid frame. A laser mounted upside down (its z axis
 * pointing down) sweeps clockwise: then `mirrored` is set and the scan's angles must be negated.
 * @return false if the transform is not finite.
 */
bool toSensorPose(const geometry_msgs::Transform& laser_in_grid, Pose2D& pose, bool& mirrored);

/*! nav_msgs/MapMetaData-compatible geometry of a grid (origin orientation = identity). */
void toMapMetaData(const GridGeometry& geometry, nav_msgs::MapMetaData& info);

/*!
 * Geometry of an OccupancyGrid. Rotated origins are not supported.
 * @return an empty string, or what is wrong (size mismatch, bad resolution, rotated origin).
 */
std::string fromMapMetaData(const nav_msgs::OccupancyGrid& msg, GridGeometry& geometry);

/*!
 * Checks that a PointCloud2 can be read as x, y, z: float32 fields inside point_step, and data,
 * row_step and point_step consistent with width x height.
 * @return an empty string, or what is wrong.
 */
std::string validateXyzCloud(const sensor_msgs::PointCloud2& msg);

/*!
 * The x, y, z of a validated PointCloud2, transformed by `transform` (e.g. sensor -> grid frame).
 * Non-finite points are kept (the core skips them).
 */
void toPclCloud(const sensor_msgs::PointCloud2& msg, const geometry_msgs::Transform& transform,
                pcl::PointCloud<pcl::PointXYZ>& cloud);

/*!
 * A fused object as a TrackedObject message: state and covariances, speed and heading with their
 * first-order standard deviations (heading std infinite at standstill), the source and V2X ids,
 * and the footprint as cell centres in the grid `g`. `lidar_track` (or null for V2X-only objects)
 * gives age and hits at `now_s`.
 */
TrackedObject toTrackedObject(const FusedObject& object, const Track* lidar_track, bool moving,
                              const GridGeometry& g, double now_s);

/*!
 * rviz markers of a confirmed object: an arrow to where it is in 1 s (at least 0.1 m), orange
 * when moving, green when standing, and its id and speed as text ("V2X " before V2X objects).
 * Marker ids are unique per object and source (lidar even, V2X odd).
 */
void appendTrackMarkers(const std_msgs::Header& header, const FusedObject& object, const TrackedObject& msg,
                        visualization_msgs::MarkerArray& markers);

}  // namespace v2x_perception
