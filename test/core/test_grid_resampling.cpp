#include <gtest/gtest.h>

#include <cmath>

#include "v2x_perception/core/grid_resampling.hpp"

using namespace v2x_perception;

namespace
{
GridGeometry geometry(double res, int w, int h, double ox, double oy)
{
  GridGeometry g;
  g.resolution_m = res;
  g.width = w;
  g.height = h;
  g.origin_x_m = ox;
  g.origin_y_m = oy;
  return g;
}

// Source value of a cell: its index, so every lookup can be checked exactly.
std::vector<float> indexValues(const GridGeometry& g)
{
  std::vector<float> v(g.size());
  for (size_t i = 0; i < v.size(); ++i)
    v[i] = static_cast<float>(i);
  return v;
}
}  // namespace

TEST(GridResampling, sameGeometryIsACopy)
{
  const GridGeometry g = geometry(0.05, 30, 20, -1.0, 2.0);
  const std::vector<float> src = indexValues(g);
  std::vector<float> out;
  resampleNearest(g, src, g, Eigen::Isometry2d::Identity(), out);
  EXPECT_EQ(out, src);
}

TEST(GridResampling, finerOffsetAndRotatedGridsLookUpTheCellUnderEachCentre)
{
  const GridGeometry src = geometry(0.1, 50, 40, -2.0, -1.0);
  const std::vector<float> values = indexValues(src);
  const GridGeometry dst = geometry(0.05, 120, 100, -3.3, -2.7);
  Eigen::Isometry2d T = Eigen::Isometry2d::Identity();
  T.rotate(0.4);
  T.translation() = Eigen::Vector2d(0.3, -0.2);
  std::vector<float> out;
  resampleNearest(src, values, dst, T, out);
  int inside = 0, outside = 0;
  for (int y = 0; y < dst.height; ++y)
    for (int x = 0; x < dst.width; ++x)
    {
      const Eigen::Vector2d p = T * Eigen::Vector2d(dst.centreX(x), dst.centreY(y));
      const CellIndex c = src.cellOf(p.x(), p.y());
      const float got = out[dst.linear(x, y)];
      if (src.contains(c))
      {
        ++inside;
        // A centre within 1e-9 cells of a border may round either way; elsewhere exact.
        const double fx = src.toGridX(p.x()), fy = src.toGridY(p.y());
        if (std::abs(fx - std::round(fx)) > 1e-6 && std::abs(fy - std::round(fy)) > 1e-6)
        {
          EXPECT_EQ(got, values[src.linear(c)]) << x << "," << y;
        }
      }
      else
      {
        ++outside;
        EXPECT_TRUE(std::isnan(got)) << x << "," << y;
      }
    }
  EXPECT_GT(inside, 1000);
  EXPECT_GT(outside, 100);
}

TEST(GridResampling, wrongSizeIsRejected)
{
  const GridGeometry g = geometry(0.05, 3, 3, 0, 0);
  std::vector<float> out;
  EXPECT_THROW(resampleNearest(g, std::vector<float>(4), g, Eigen::Isometry2d::Identity(), out),
               std::invalid_argument);
}
