// StaticMapper (OctoMap) on generated depth-camera clouds of a room, save/load round trips.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <set>
#include <tuple>
#include <fstream>
#include <stdexcept>
#include <string>
#include <unistd.h>

#include "synthetic_3d_scene.hpp"
#include "v2x_perception/core/static_mapper.hpp"

using namespace v2x_perception;

namespace
{
/*! A 6 m x 4 m room, walls 2.5 m high, a 1 m x 0.6 m table (0.75 m) in the middle. */
synthetic::Scene room()
{
  synthetic::Scene s;
  s.boxes.push_back({ -0.1, -0.1, 0.0, 6.1, 0.0, 2.5 });  // south wall
  s.boxes.push_back({ -0.1, 4.0, 0.0, 6.1, 4.1, 2.5 });   // north wall
  s.boxes.push_back({ -0.1, 0.0, 0.0, 0.0, 4.0, 2.5 });   // west wall
  s.boxes.push_back({ 6.0, 0.0, 0.0, 6.1, 4.0, 2.5 });    // east wall
  s.boxes.push_back({ 2.5, 1.7, 0.0, 3.5, 2.3, 0.75 });   // table
  return s;
}

struct View
{
  double origin[3];
  double yaw, pitch;
};

const View kViews[] = {
  { { 0.5, 2.0, 1.0 }, 0.0, -0.25 },           { { 5.5, 2.0, 1.0 }, M_PI, -0.25 },
  { { 3.0, 0.4, 1.0 }, M_PI / 2, -0.25 },      { { 3.0, 3.6, 1.0 }, -M_PI / 2, -0.25 },
  { { 0.5, 0.5, 1.0 }, M_PI / 4, -0.1 },       { { 5.5, 3.5, 1.0 }, -3 * M_PI / 4, -0.1 },
};

StaticMapper mappedRoom(size_t* points = nullptr)
{
  StaticMapperParams p;
  p.max_range_m = 7.0;
  StaticMapper mapper(p);
  const synthetic::Scene scene = room();
  for (const View& v : kViews)
  {
    const auto cloud = synthetic::toCloud(synthetic::depthCamera(scene, v.origin, v.yaw, v.pitch, 80, 60, 69.0, 42.0, 7.0));
    const size_t n = mapper.insert(cloud, Eigen::Vector3f(v.origin[0], v.origin[1], v.origin[2]));
    if (points)
      *points += n;
  }
  return mapper;
}

/*! Mapping the room takes a while: it is built once and shared (tests do not change it). */
StaticMapper& sharedRoom(size_t* points = nullptr)
{
  static size_t inserted = 0;
  static StaticMapper mapper = mappedRoom(&inserted);
  if (points)
    *points = inserted;
  return mapper;
}

int8_t cellAt(const GridGeometry& g, const std::vector<int8_t>& cells, double x, double y)
{
  const CellIndex c = g.cellOf(x, y);
  return g.contains(c) ? cells[g.linear(c)] : int8_t(-2);
}

std::string tempPath(const std::string& name)
{
  return "/tmp/v2x_static_mapper_" + std::to_string(getpid()) + "_" + name;
}
}  // namespace

TEST(StaticMapper, ProjectsWallsAndTableOccupiedAndTheFloorBetweenFree)
{
  size_t points = 0;
  const StaticMapper& mapper = sharedRoom(&points);
  EXPECT_GT(points, 20000u);
  EXPECT_EQ(mapper.insertedClouds(), 6u);
  GridGeometry g;
  std::vector<int8_t> cells;
  ASSERT_TRUE(mapper.project2D(g, cells));
  EXPECT_DOUBLE_EQ(g.resolution_m, 0.05);
  EXPECT_EQ(cells.size(), g.size());
  // Walls (inner faces) and the table are occupied: the cell on either side of the face.
  auto faceOccupied = [&](double x, double y, bool along_x) {
    const double d = 0.025;
    return cellAt(g, cells, along_x ? x - d : x, along_x ? y : y - d) == 100 ||
           cellAt(g, cells, along_x ? x + d : x, along_x ? y : y + d) == 100;
  };
  EXPECT_TRUE(faceOccupied(6.0, 2.0, true)) << "east wall";
  EXPECT_TRUE(faceOccupied(0.0, 2.0, true)) << "west wall";
  EXPECT_TRUE(faceOccupied(3.0, 4.0, false)) << "north wall";
  EXPECT_TRUE(faceOccupied(3.0, 0.0, false)) << "south wall";
  EXPECT_TRUE(faceOccupied(2.5, 2.0, true)) << "table edge";
  // The open floor between the cameras and the table is free; outside the room nothing is known.
  EXPECT_EQ(cellAt(g, cells, 1.5, 2.0), 0);
  EXPECT_EQ(cellAt(g, cells, 4.5, 1.0), 0);
  int occupied_inside = 0, free_cells = 0;
  for (double y = 0.3; y < 1.5; y += 0.05)
    for (double x = 0.3; x < 5.7; x += 0.05)
    {
      occupied_inside += cellAt(g, cells, x, y) == 100;
      free_cells += cellAt(g, cells, x, y) == 0;
    }
  EXPECT_EQ(occupied_inside, 0) << "no phantom obstacles on the open floor";
  EXPECT_GT(free_cells, 2000);
}

TEST(StaticMapper, OccupiedVoxelsLieOnSurfacesAndTheCloudMapIsVoxelFiltered)
{
  size_t points = 0;
  const StaticMapper& mapper = sharedRoom(&points);
  const auto voxels = mapper.occupiedVoxels();
  ASSERT_GT(voxels.size(), 1000u);
  const synthetic::Scene scene = room();
  for (const auto& v : voxels)
  {
    EXPECT_GT(v.probability, 0.5f);
    // Each occupied voxel touches a box (walls, table) or the floor.
    bool on_surface = v.z < v.size_m;
    for (const auto& b : scene.boxes)
      on_surface = on_surface || (v.x + v.size_m >= b.min_x && v.x - v.size_m <= b.max_x && v.y + v.size_m >= b.min_y &&
                                  v.y - v.size_m <= b.max_y && v.z + v.size_m >= b.min_z && v.z - v.size_m <= b.max_z);
    ASSERT_TRUE(on_surface) << "voxel at " << v.x << ", " << v.y << ", " << v.z;
  }
  EXPECT_GT(mapper.cloudMap().size(), 1000u);
  EXPECT_LT(mapper.cloudMap().size(), points);
  std::set<std::tuple<int, int, int>> voxel_keys;  // voxel-filtered: one point per 0.05 m voxel
  for (const auto& p : mapper.cloudMap())
    voxel_keys.insert({ static_cast<int>(std::floor(p.x / 0.05f)), static_cast<int>(std::floor(p.y / 0.05f)),
                        static_cast<int>(std::floor(p.z / 0.05f)) });
  EXPECT_EQ(voxel_keys.size(), mapper.cloudMap().size());
}

TEST(StaticMapper, SaveAndLoadRoundTripBothFormats)
{
  const StaticMapper& mapper = sharedRoom();
  GridGeometry g0;
  std::vector<int8_t> cells0;
  ASSERT_TRUE(mapper.project2D(g0, cells0));
  for (const std::string ext : { ".bt", ".ot" })
  {
    const std::string path = tempPath("room" + ext);
    ASSERT_EQ(mapper.save(path), "");
    StaticMapper loaded{ StaticMapperParams() };
    ASSERT_EQ(loaded.load(path), "") << ext;
    GridGeometry g1;
    std::vector<int8_t> cells1;
    ASSERT_TRUE(loaded.project2D(g1, cells1));
    EXPECT_EQ(g1.width, g0.width);
    EXPECT_EQ(g1.height, g0.height);
    EXPECT_DOUBLE_EQ(g1.origin_x_m, g0.origin_x_m);
    EXPECT_EQ(cells1, cells0) << ext << ": the 2D map survives the round trip";
    EXPECT_EQ(loaded.occupiedVoxels().size(), mapper.occupiedVoxels().size()) << ext;
    if (ext == ".ot")
    {
      // Full probabilities: every leaf keeps its log-odds.
      for (auto it = mapper.tree().begin_leafs(); it != mapper.tree().end_leafs(); ++it)
      {
        const octomap::OcTreeNode* n = loaded.tree().search(it.getKey(), it.getDepth());
        ASSERT_NE(n, nullptr);
        ASSERT_FLOAT_EQ(n->getLogOdds(), it->getLogOdds());
      }
    }
    std::remove(path.c_str());
  }
}

TEST(StaticMapper, BadFilesFailCleanlyAndKeepTheMap)
{
  StaticMapper& mapper = sharedRoom();
  const size_t nodes = mapper.tree().size();
  EXPECT_NE(mapper.save("/nonexistent_dir/map.bt"), "");
  EXPECT_NE(mapper.save(tempPath("map.txt")), "") << "unknown extension";
  const std::string garbage = tempPath("garbage.ot");
  std::ofstream(garbage) << "not an octree\n";
  EXPECT_NE(mapper.load(garbage), "");
  EXPECT_NE(mapper.load(tempPath("missing.bt")), "");
  EXPECT_EQ(mapper.tree().size(), nodes) << "a failed load keeps the current map";
  std::remove(garbage.c_str());
}

TEST(StaticMapper, MapServerFilesMatchTheGrid)
{
  const StaticMapper& mapper = sharedRoom();
  GridGeometry g;
  std::vector<int8_t> cells;
  ASSERT_TRUE(mapper.project2D(g, cells));
  const std::string pgm = tempPath("room.pgm"), yaml = tempPath("room.yaml");
  ASSERT_EQ(saveMapServerFiles(pgm, yaml, g, cells), "");
  std::ifstream in(pgm, std::ios::binary);
  std::string magic, comment;
  int w = 0, h = 0, maxval = 0;
  in >> magic;
  in.ignore();
  std::getline(in, comment);
  in >> w >> h >> maxval;
  in.ignore();
  ASSERT_EQ(magic, "P5");
  ASSERT_EQ(w, g.width);
  ASSERT_EQ(h, g.height);
  std::vector<unsigned char> pixels(static_cast<size_t>(w) * h);
  in.read(reinterpret_cast<char*>(pixels.data()), static_cast<std::streamsize>(pixels.size()));
  ASSERT_TRUE(in);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
    {
      const int8_t c = cells[g.linear(x, y)];
      const unsigned char expected = c == 100 ? 0 : (c == 0 ? 254 : 205);
      ASSERT_EQ(pixels[static_cast<size_t>(h - 1 - y) * w + x], expected) << "row 0 of the PGM is the top";
    }
  std::ifstream y(yaml);
  std::string text((std::istreambuf_iterator<char>(y)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("resolution: 0.05"), std::string::npos);
  EXPECT_NE(text.find("image: " + pgm.substr(pgm.find_last_of('/') + 1)), std::string::npos);
  std::remove(pgm.c_str());
  std::remove(yaml.c_str());
  EXPECT_NE(saveMapServerFiles(pgm, yaml, g, std::vector<int8_t>(3)), "");
}

TEST(StaticMapper, RejectsInvalidParameters)
{
  StaticMapperParams p;
  p.hit_probability = 0.4;
  EXPECT_THROW(StaticMapper{ p }, std::invalid_argument);
  p = StaticMapperParams();
  p.projection_max_z_m = p.projection_min_z_m;
  EXPECT_THROW(StaticMapper{ p }, std::invalid_argument);
}
