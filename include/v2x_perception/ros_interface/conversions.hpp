#pragma once

// STL
#include <string>
#include <vector>

// ROS
#include <geometry_msgs/Transform.h>
#include <nav_msgs/OccupancyGrid.h>
#include <sensor_msgs/LaserScan.h>
#include <sensor_msgs/PointCloud2.h>

// PCL
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

// v2x_perception
#include "v2x_perception/core/grid_geometry.hpp"
#include "v2x_perception/core/scan_integrator.hpp"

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

}  // namespace v2x_perception
