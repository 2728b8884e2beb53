#pragma once

// STL
#include <cmath>
#include <cstddef>
#include <cstdint>

namespace v2x_perception
{
/*! Integer cell index; (0, 0) is the cell at the grid origin (lower-left corner). */
struct CellIndex
{
  int x = 0;
  int y = 0;
  bool operator==(const CellIndex& o) const { return x == o.x && y == o.y; }
};

/*!
 * Geometry of an axis-aligned 2D grid: resolution, size, origin of the lower-left corner.
 * Cell (i, j) covers [origin_x + i*res, origin_x + (i+1)*res) x [origin_y + j*res, ...): a point
 * on a border belongs to the cell above/right of it. Row-major storage, x fastest, like
 * nav_msgs/OccupancyGrid.
 */
struct GridGeometry
{
  double resolution_m = 0.05;  //!< Cell edge [m].
  int width = 0;               //!< Cells along x.
  int height = 0;              //!< Cells along y.
  double origin_x_m = 0.0;     //!< World x of the lower-left corner [m].
  double origin_y_m = 0.0;     //!< World y of the lower-left corner [m].

  size_t size() const { return static_cast<size_t>(width) * static_cast<size_t>(height); }
  bool valid() const { return resolution_m > 0.0 && std::isfinite(resolution_m) && width > 0 && height > 0; }
  bool operator==(const GridGeometry& o) const
  {
    return width == o.width && height == o.height && resolution_m == o.resolution_m && origin_x_m == o.origin_x_m &&
           origin_y_m == o.origin_y_m;
  }
  bool operator!=(const GridGeometry& o) const { return !(*this == o); }

  /*! Continuous grid coordinates (cells) of a world point. */
  double toGridX(double x_m) const { return (x_m - origin_x_m) / resolution_m; }
  double toGridY(double y_m) const { return (y_m - origin_y_m) / resolution_m; }

  CellIndex cellOf(double x_m, double y_m) const
  {
    return { static_cast<int>(std::floor(toGridX(x_m))), static_cast<int>(std::floor(toGridY(y_m))) };
  }
  bool contains(CellIndex c) const { return c.x >= 0 && c.y >= 0 && c.x < width && c.y < height; }
  size_t linear(CellIndex c) const { return static_cast<size_t>(c.y) * width + c.x; }
  size_t linear(int x, int y) const { return static_cast<size_t>(y) * width + x; }

  /*! World coordinates of a cell centre [m]. */
  double centreX(int cx) const { return origin_x_m + (cx + 0.5) * resolution_m; }
  double centreY(int cy) const { return origin_y_m + (cy + 0.5) * resolution_m; }
};

}  // namespace v2x_perception
