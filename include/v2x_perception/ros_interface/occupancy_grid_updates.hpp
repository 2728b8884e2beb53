#pragma once

// STL
#include <string>
#include <vector>

// ROS
#include <map_msgs/OccupancyGridUpdate.h>
#include <nav_msgs/OccupancyGrid.h>
#include <ros/ros.h>

namespace v2x_perception
{
/*!
 * Publishes a grid the way costmap_2d does: the full nav_msgs/OccupancyGrid on `topic` (latched)
 * when its geometry changes and every `full_grid_period_s`, and in between only what changed, as
 * map_msgs/OccupancyGridUpdate on `topic`_updates (what rviz's Map display and costmap_2d's
 * StaticLayer apply to the last full grid). With `block_rows` = 0 an update is the bounding box of
 * all changed cells, one message per publish(): what costmap_2d's StaticLayer expects (it keeps
 * the window of the last update it got for the master costmap) and what a consumer that
 * processes every message (the prediction on dynamic_grid) needs. With `block_rows` > 0 it is
 * one message per band of that many rows with changes (the bounding box of the changes in that
 * band; one empty update when nothing changed), for viewers over a network: changes a few cells
 * wide far apart (a static layer) give one bounding box of a third of the grid. With
 * full_grid_period_s = 0 every publish() sends the full grid (nothing on _updates).
 */
class OccupancyGridPublisher
{
public:
  OccupancyGridPublisher() = default;
  OccupancyGridPublisher(ros::NodeHandle& nh, const std::string& topic, double full_grid_period_s,
                         uint32_t queue_size = 1, int block_rows = 0);

  /*! Anyone listening (full grid or updates)? Callers skip building the data if not. */
  bool wanted() const;
  void publish(const std_msgs::Header& header, const nav_msgs::MapMetaData& info, const std::vector<int8_t>& data);

private:
  bool needFull(const std_msgs::Header& header, const nav_msgs::MapMetaData& info) const;
  /*! The update of rows [y0, y0 + rows) (empty window if none changed there); sent_ follows. */
  map_msgs::OccupancyGridUpdatePtr update(const std_msgs::Header& header, const nav_msgs::MapMetaData& info,
                                          const std::vector<int8_t>& data, int y0, int rows);

  ros::Publisher full_pub_, updates_pub_;
  double full_grid_period_s_ = 0.0;
  int block_rows_ = 0;
  bool have_sent_ = false;  //!< sent_ is what a receiver of every message holds
  std::vector<int8_t> sent_;
  nav_msgs::MapMetaData sent_info_;
  std::string sent_frame_;
  ros::Time last_full_stamp_;
};

/*!
 * The receiving side: holds the last full grid and applies updates to it (as rviz does), copy
 * on write: a full grid is kept by pointer, and a grid someone else still holds is never patched.
 * An update that does not fit the held grid, or arrives before any full grid, is refused.
 */
class OccupancyGridAssembler
{
public:
  void setFull(const nav_msgs::OccupancyGrid::ConstPtr& msg);
  /*! @return an empty string, or why the update was refused (the held grid is unchanged). */
  std::string apply(const map_msgs::OccupancyGridUpdate& update);
  /*! The grid as it stands (null before the first full grid). */
  nav_msgs::OccupancyGrid::ConstPtr current() const { return current_; }

private:
  nav_msgs::OccupancyGrid::ConstPtr current_;
  nav_msgs::OccupancyGridPtr own_;  //!< current_ when it is our patched copy
};

}  // namespace v2x_perception
