#include "v2x_perception/ros_interface/occupancy_grid_updates.hpp"

// v2x_perception
#include "v2x_perception/core/grid_change.hpp"

namespace v2x_perception
{
namespace
{
bool sameGeometry(const nav_msgs::MapMetaData& a, const nav_msgs::MapMetaData& b)
{
  return a.width == b.width && a.height == b.height && a.resolution == b.resolution && a.origin == b.origin;
}
}  // namespace

OccupancyGridPublisher::OccupancyGridPublisher(ros::NodeHandle& nh, const std::string& topic,
                                               double full_grid_period_s, uint32_t queue_size, int block_rows)
  : full_grid_period_s_(std::max(0.0, full_grid_period_s)), block_rows_(std::max(0, block_rows))
{
  // Latched when updates follow, so that a late rviz gets the grid the updates apply to.
  full_pub_ = nh.advertise<nav_msgs::OccupancyGrid>(topic, queue_size, full_grid_period_s_ > 0.0);
  // A lost update leaves a receiver wrong until the next full grid: a deeper queue for the small
  // ones, deep enough for the bands of a few publications of a 4096-row grid.
  if (full_grid_period_s_ > 0.0)
    updates_pub_ = nh.advertise<map_msgs::OccupancyGridUpdate>(
        topic + "_updates", block_rows_ > 0 ? std::max<uint32_t>(queue_size, 1024) : std::max<uint32_t>(queue_size, 10));
}

bool OccupancyGridPublisher::wanted() const
{
  return full_pub_.getNumSubscribers() > 0 || (updates_pub_ && updates_pub_.getNumSubscribers() > 0);
}

bool OccupancyGridPublisher::needFull(const std_msgs::Header& header, const nav_msgs::MapMetaData& info) const
{
  if (full_grid_period_s_ <= 0.0 || !have_sent_ || header.frame_id != sent_frame_ || !sameGeometry(info, sent_info_))
    return true;
  // A stamp that went backwards (bag loop) restarts the period.
  return header.stamp < last_full_stamp_ || (header.stamp - last_full_stamp_).toSec() >= full_grid_period_s_;
}

void OccupancyGridPublisher::publish(const std_msgs::Header& header, const nav_msgs::MapMetaData& info,
                                     const std::vector<int8_t>& data)
{
  if (!full_pub_)
    return;
  if (!wanted())
  {
    have_sent_ = false;  // nobody holds what was sent: the next listener starts from a full grid
    return;
  }
  if (needFull(header, info))
  {
    nav_msgs::OccupancyGridPtr msg(new nav_msgs::OccupancyGrid);
    msg->header = header;
    msg->info = info;
    msg->data = data;
    full_pub_.publish(msg);  // shared pointer: zero-copy to nodelets in the same manager
    if (full_grid_period_s_ > 0.0)
    {
      sent_ = data;
      sent_info_ = info;
      sent_frame_ = header.frame_id;
      last_full_stamp_ = header.stamp;
      have_sent_ = true;
    }
    return;
  }
  const int height = static_cast<int>(info.height);
  if (block_rows_ == 0)
  {
    updates_pub_.publish(update(header, info, data, 0, height));
    return;
  }
  bool sent_any = false;
  for (int y0 = 0; y0 < height; y0 += block_rows_)
  {
    map_msgs::OccupancyGridUpdatePtr msg = update(header, info, data, y0, std::min(block_rows_, height - y0));
    if (msg->width == 0 && (sent_any || y0 + block_rows_ < height))
      continue;  // (the last band goes out empty if no band changed: it carries the stamp)
    updates_pub_.publish(msg);
    sent_any = true;
  }
}

map_msgs::OccupancyGridUpdatePtr OccupancyGridPublisher::update(const std_msgs::Header& header,
                                                                const nav_msgs::MapMetaData& info,
                                                                const std::vector<int8_t>& data, int y0, int rows)
{
  const size_t offset = static_cast<size_t>(y0) * info.width;
  CellWindow w = changedWindow(sent_.data() + offset, data.data() + offset, static_cast<int>(info.width), rows);
  w.y += y0;
  map_msgs::OccupancyGridUpdatePtr msg(new map_msgs::OccupancyGridUpdate);
  msg->header = header;
  // An empty window still goes out: it carries the stamp (the grid is current at this time).
  if (!w.empty())
  {
    msg->x = w.x;
    msg->y = w.y;
    msg->width = static_cast<uint32_t>(w.width);
    msg->height = static_cast<uint32_t>(w.height);
    msg->data.resize(static_cast<size_t>(w.width) * w.height);
    for (int y = 0; y < w.height; ++y)
    {
      const size_t from = static_cast<size_t>(w.y + y) * info.width + w.x;
      std::copy(data.begin() + from, data.begin() + from + w.width, msg->data.begin() + static_cast<size_t>(y) * w.width);
      std::copy(data.begin() + from, data.begin() + from + w.width, sent_.begin() + from);
    }
  }
  return msg;
}

void OccupancyGridAssembler::setFull(const nav_msgs::OccupancyGrid::ConstPtr& msg)
{
  current_ = msg;
  own_.reset();
}

std::string OccupancyGridAssembler::apply(const map_msgs::OccupancyGridUpdate& u)
{
  if (!current_)
    return "no full grid received yet";
  const nav_msgs::OccupancyGrid& g = *current_;
  if (u.header.frame_id != g.header.frame_id)
    return "update in frame '" + u.header.frame_id + "', the grid is in '" + g.header.frame_id + "'";
  if (u.header.stamp < g.header.stamp)
    return "update older than the grid it would apply to";
  const int64_t x = u.x, y = u.y, w = u.width, h = u.height;
  if (x < 0 || y < 0 || x + w > g.info.width || y + h > g.info.height)
    return "update window outside the grid";
  if (u.data.size() != static_cast<size_t>(w * h))
    return "update data size " + std::to_string(u.data.size()) + " != width x height " + std::to_string(w * h);
  // current_ and own_ are the two references of a copy nobody else holds.
  if (!own_ || own_.use_count() > 2)
    own_.reset(new nav_msgs::OccupancyGrid(g));
  for (int64_t r = 0; r < h; ++r)
    std::copy(u.data.begin() + r * w, u.data.begin() + (r + 1) * w,
              own_->data.begin() + (y + r) * own_->info.width + x);
  own_->header.stamp = u.header.stamp;
  current_ = own_;
  return "";
}

}  // namespace v2x_perception
