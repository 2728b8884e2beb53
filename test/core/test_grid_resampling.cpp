#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>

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
  resampleNearest(g, src, g, Eigen::Isometry2d::Identity(), -1.0f, out);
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
  resampleNearest(src, values, dst, T, std::numeric_limits<float>::quiet_NaN(), out);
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
  EXPECT_THROW(resampleNearest(g, std::vector<float>(4), g, Eigen::Isometry2d::Identity(), 0.0f, out),
               std::invalid_argument);
}

TEST(GridResampling, bandsResampleAsBytesWithUnknownOutside)
{
  const GridGeometry src = geometry(0.1, 4, 2, 0.0, 0.0);
  const std::vector<int8_t> bands{ 0, 20, 40, 70, 100, -1, 0, 100 };
  const GridGeometry dst = geometry(0.05, 10, 2, 0.0, 0.0);  // 0.5 m wide: one source cell past the end
  std::vector<int8_t> out;
  resampleNearest(src, bands, dst, Eigen::Isometry2d::Identity(), int8_t{ -1 }, out);
  // Both destination rows lie in the source's first row (0.1 m tall).
  EXPECT_EQ(out, (std::vector<int8_t>{ 0, 0, 20, 20, 40, 40, 70, 70, -1, -1, 0, 0, 20, 20, 40, 40, 70, 70, -1, -1 }));
}
