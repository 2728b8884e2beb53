#include <gtest/gtest.h>

#include <cstdint>

#include <map_msgs/OccupancyGridUpdate.h>
#include <nav_msgs/OccupancyGrid.h>

#include "v2x_perception/ros_interface/occupancy_grid_updates.hpp"

using namespace v2x_perception;

namespace
{
nav_msgs::OccupancyGridPtr grid(uint32_t w, uint32_t h, int8_t value, double stamp_s = 1.0)
{
  nav_msgs::OccupancyGridPtr g(new nav_msgs::OccupancyGrid);
  g->header.frame_id = "map";
  g->header.stamp.fromSec(stamp_s);
  g->info.width = w;
  g->info.height = h;
  g->info.resolution = 0.05f;
  g->data.assign(static_cast<size_t>(w) * h, value);
  return g;
}

map_msgs::OccupancyGridUpdate update(int x, int y, uint32_t w, uint32_t h, int8_t value, double stamp_s = 2.0)
{
  map_msgs::OccupancyGridUpdate u;
  u.header.frame_id = "map";
  u.header.stamp.fromSec(stamp_s);
  u.x = x;
  u.y = y;
  u.width = w;
  u.height = h;
  u.data.assign(static_cast<size_t>(w) * h, value);
  return u;
}
}  // namespace

TEST(OccupancyGridAssembler, AppliesAWindowWhereRvizWould)
{
  OccupancyGridAssembler a;
  a.setFull(grid(6, 4, 0));
  ASSERT_EQ(a.apply(update(2, 1, 3, 2, 70)), "");
  const nav_msgs::OccupancyGrid& g = *a.current();
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 6; ++x)
      EXPECT_EQ(g.data[y * 6 + x], (x >= 2 && x < 5 && y >= 1 && y < 3) ? 70 : 0) << x << "," << y;
  EXPECT_DOUBLE_EQ(g.header.stamp.toSec(), 2.0);
  // An empty window only moves the stamp.
  ASSERT_EQ(a.apply(update(0, 0, 0, 0, 0, 3.0)), "");
  EXPECT_DOUBLE_EQ(a.current()->header.stamp.toSec(), 3.0);
  EXPECT_EQ(a.current()->data[1 * 6 + 2], 70);
}

TEST(OccupancyGridAssembler, RefusesWhatDoesNotFitAndKeepsTheGrid)
{
  OccupancyGridAssembler a;
  EXPECT_NE(a.apply(update(0, 0, 1, 1, 20)), "");  // before any full grid
  a.setFull(grid(6, 4, 0));
  EXPECT_NE(a.apply(update(4, 0, 3, 1, 20)), "");     // past the right edge
  EXPECT_NE(a.apply(update(0, 3, 1, 2, 20)), "");     // past the top
  EXPECT_NE(a.apply(update(-1, 0, 1, 1, 20)), "");    // negative
  map_msgs::OccupancyGridUpdate short_data = update(0, 0, 2, 2, 20);
  short_data.data.pop_back();
  EXPECT_NE(a.apply(short_data), "");
  EXPECT_NE(a.apply(update(0, 0, 1, 1, 20, 0.5)), "");  // older than the grid
  map_msgs::OccupancyGridUpdate other_frame = update(0, 0, 1, 1, 20);
  other_frame.header.frame_id = "odom";
  EXPECT_NE(a.apply(other_frame), "");
  for (int8_t v : a.current()->data)
    EXPECT_EQ(v, 0);
}

TEST(OccupancyGridAssembler, NeverPatchesAGridSomeoneElseHolds)
{
  OccupancyGridAssembler a;
  const nav_msgs::OccupancyGridPtr full = grid(4, 4, 0);
  a.setFull(full);
  ASSERT_EQ(a.apply(update(0, 0, 1, 1, 100)), "");
  EXPECT_EQ(full->data[0], 0);  // the received message is untouched
  const nav_msgs::OccupancyGrid::ConstPtr held = a.current();
  ASSERT_EQ(a.apply(update(1, 0, 1, 1, 100, 3.0)), "");
  EXPECT_EQ(held->data[1], 0);  // a grid a consumer kept is not patched under it
  EXPECT_EQ(a.current()->data[0], 100);
  EXPECT_EQ(a.current()->data[1], 100);
  // A new full grid replaces everything patched so far.
  a.setFull(grid(4, 4, 40, 4.0));
  EXPECT_EQ(a.current()->data[0], 40);
}
