#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include <nav_msgs/OccupancyGrid.h>
#include <sensor_msgs/PointCloud2.h>

#include "v2x_perception/ros_interface/conversions.hpp"

using namespace v2x_perception;

namespace
{
sensor_msgs::PointCloud2 xyzCloud(uint32_t width = 4)
{
  sensor_msgs::PointCloud2 c;
  c.height = 1;
  c.width = width;
  c.point_step = 16;
  c.row_step = c.point_step * width;
  for (const auto& [name, offset] : { std::pair<const char*, uint32_t>{ "x", 0 }, { "y", 4 }, { "z", 8 } })
  {
    sensor_msgs::PointField f;
    f.name = name;
    f.offset = offset;
    f.datatype = sensor_msgs::PointField::FLOAT32;
    f.count = 1;
    c.fields.push_back(f);
  }
  c.data.assign(c.row_step * c.height, 0);
  return c;
}
}  // namespace

TEST(ValidateXyzCloud, aWellFormedCloudPasses)
{
  EXPECT_EQ(validateXyzCloud(xyzCloud()), "");
}

TEST(ValidateXyzCloud, fieldOffsetsNearTwoToThe32DoNotWrapPastTheCheck)
{
  for (uint32_t offset : { 0xFFFFFFFCu, 0xFFFFFFFDu, 0xFFFFFFFEu, 0xFFFFFFFFu })
  {
    sensor_msgs::PointCloud2 c = xyzCloud();
    c.fields[0].offset = offset;
    EXPECT_NE(validateXyzCloud(c).find("outside point_step"), std::string::npos) << offset;
  }
}

TEST(ValidateXyzCloud, hostileHeadersAreRejected)
{
  sensor_msgs::PointCloud2 c = xyzCloud();
  c.point_step = 0;
  c.row_step = 0;
  c.data.clear();
  EXPECT_NE(validateXyzCloud(c), "");

  c = xyzCloud();
  c.row_step = c.point_step * c.width - 1;
  EXPECT_NE(validateXyzCloud(c).find("row_step"), std::string::npos);

  c = xyzCloud();
  c.data.resize(c.data.size() - 1);
  EXPECT_NE(validateXyzCloud(c).find("data bytes"), std::string::npos);

  c = xyzCloud();
  c.fields[2].count = 2;
  EXPECT_NE(validateXyzCloud(c).find("single float32"), std::string::npos);

  c = xyzCloud();
  c.width = 0x80000000u;  // row_step * height no longer matches the data
  EXPECT_NE(validateXyzCloud(c), "");
}

TEST(FromMapMetaData, sizesNoIntHoldsAreRejectedBeforeAnyCast)
{
  nav_msgs::OccupancyGrid g;
  g.info.resolution = 0.05f;
  g.info.width = 0x80000000u;
  g.info.height = 1;
  g.info.origin.orientation.w = 1.0;
  GridGeometry geometry;
  EXPECT_NE(fromMapMetaData(g, geometry).find("too large"), std::string::npos);
  g.info.width = 2;
  g.info.height = 3;
  g.data.assign(6, 0);
  EXPECT_EQ(fromMapMetaData(g, geometry), "");
  EXPECT_EQ(geometry.width, 2);
  EXPECT_EQ(geometry.height, 3);
}

TEST(ToPclCloud, anEmptyCloudGivesAnEmptyCloudAndPointsAreTransformed)
{
  sensor_msgs::PointCloud2 c = xyzCloud(0);
  geometry_msgs::Transform t;
  t.rotation.w = 1.0;
  t.translation.x = 1.0;
  pcl::PointCloud<pcl::PointXYZ> out;
  out.push_back(pcl::PointXYZ(9.f, 9.f, 9.f));
  toPclCloud(c, t, out);  // UBSan: pcl itself would bind a reference to element 0 of nothing
  EXPECT_EQ(out.size(), 0u);
  c = xyzCloud(1);
  const float p[3] = { 0.5f, -1.f, 2.f };
  std::memcpy(c.data.data(), p, sizeof(p));
  toPclCloud(c, t, out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_FLOAT_EQ(out[0].x, 1.5f);
  EXPECT_FLOAT_EQ(out[0].y, -1.f);
  EXPECT_FLOAT_EQ(out[0].z, 2.f);
}

namespace
{
FusedObject walker(double vx, double vy)
{
  FusedObject fo;
  fo.id = 7;
  fo.source = kSourceLidar | kSourceV2X;
  fo.position_m = Eigen::Vector2d(2.0, 3.0);
  fo.prediction.velocity_mps = Eigen::Vector2d(vx, vy);
  fo.prediction.velocity_covariance_m2ps2 << 0.04, 0.0, 0.0, 0.01;
  fo.prediction.position_covariance_m2 << 0.09, 0.01, 0.01, 0.04;
  fo.prediction.cells = { { 10, 20, 0.9f }, { 11, 20, 0.5f } };
  fo.v2x_source_ids = { "3:12" };
  return fo;
}
}  // namespace

TEST(Conversions, trackedObjectCarriesSpeedHeadingAndTheirStd)
{
  GridGeometry g;
  g.resolution_m = 0.1;
  g.width = g.height = 50;
  g.origin_x_m = -1.0;
  // id, state, filter, hits, misses, first and last hit stamps, last detection, history
  const Track t{ 0,  TrackState::kConfirmed,
                 ConstantVelocityFilter(Eigen::Vector2d::Zero(), Eigen::Matrix2d::Identity(), 1.0, 4.0),
                 9,  0,
                 4.0, 9.9,
                 {}, {} };
  const TrackedObject o = toTrackedObject(walker(1.0, 0.0), &t, true, g, 10.0);
  EXPECT_EQ(o.id, 7u);
  EXPECT_DOUBLE_EQ(o.age_s, 6.0);
  EXPECT_EQ(o.hits, 9u);
  EXPECT_DOUBLE_EQ(o.speed, 1.0);
  EXPECT_DOUBLE_EQ(o.heading, 0.0);
  EXPECT_DOUBLE_EQ(o.speed_std, 0.2);           // along the velocity: sqrt(0.04)
  EXPECT_DOUBLE_EQ(o.heading_std, 0.1);         // across it, over the speed: sqrt(0.01) / 1
  EXPECT_DOUBLE_EQ(o.position_covariance[1], 0.01);
  ASSERT_EQ(o.footprint_cells.size(), 2u);
  EXPECT_DOUBLE_EQ(o.footprint_cells[0].x, -1.0 + 10.5 * 0.1);  // cell centres in the grid frame
  EXPECT_DOUBLE_EQ(o.footprint_cells[0].y, 20.5 * 0.1);
  EXPECT_FLOAT_EQ(o.footprint_probabilities[1], 0.5f);
  EXPECT_EQ(o.v2x_source_ids, std::vector<std::string>{ "3:12" });
  // Standing: no heading, its std infinite; a V2X-only object has no lidar age.
  const TrackedObject s = toTrackedObject(walker(0.0, 0.0), nullptr, false, g, 10.0);
  EXPECT_DOUBLE_EQ(s.speed, 0.0);
  EXPECT_TRUE(std::isinf(s.heading_std));
  EXPECT_DOUBLE_EQ(s.age_s, 0.0);
}

TEST(Conversions, trackMarkersAreAnArrowForOneSecondAndTheIdText)
{
  GridGeometry g;
  g.width = g.height = 10;
  const FusedObject fo = walker(0.0, 2.0);
  const TrackedObject o = toTrackedObject(fo, nullptr, true, g, 0.0);
  std_msgs::Header h;
  h.frame_id = "map";
  visualization_msgs::MarkerArray markers;
  appendTrackMarkers(h, fo, o, markers);
  ASSERT_EQ(markers.markers.size(), 2u);
  const visualization_msgs::Marker& arrow = markers.markers[0];
  EXPECT_EQ(arrow.type, visualization_msgs::Marker::ARROW);
  ASSERT_EQ(arrow.points.size(), 2u);
  EXPECT_NEAR(arrow.points[1].x, 2.0, 1e-12);
  EXPECT_NEAR(arrow.points[1].y, 5.0, 1e-12);  // 2 m/s for 1 s along +y
  EXPECT_EQ(arrow.id, 7 * 2);                  // lidar and V2X: even (a V2X-only object: odd)
  EXPECT_EQ(markers.markers[1].text, "V2X 7: 2.00 m/s");
}
