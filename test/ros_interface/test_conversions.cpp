#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <limits>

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
