#pragma once

// STL
#include <cstdint>

namespace v2x_perception
{
/*! A rectangle of cells: columns [x, x + width), rows [y, y + height). */
struct CellWindow
{
  int x = 0;
  int y = 0;
  int width = 0;
  int height = 0;
  bool empty() const { return width <= 0 || height <= 0; }
};

/*!
 * The smallest window that holds every cell in which two row-major grids of the same size
 * differ (empty when they are equal). What a map_msgs/OccupancyGridUpdate must carry so that a
 * receiver holding `before` ends up with `after`.
 */
CellWindow changedWindow(const int8_t* before, const int8_t* after, int width, int height);

}  // namespace v2x_perception
