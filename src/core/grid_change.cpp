#include "v2x_perception/core/grid_change.hpp"

// STL
#include <algorithm>
#include <cstring>

namespace v2x_perception
{
CellWindow changedWindow(const int8_t* before, const int8_t* after, int width, int height)
{
  CellWindow w;
  if (width <= 0 || height <= 0)
    return w;
  const size_t row = static_cast<size_t>(width);
  int min_x = width, max_x = -1, min_y = -1, max_y = -1;
  for (int y = 0; y < height; ++y)
  {
    const int8_t* b = before + y * row;
    const int8_t* a = after + y * row;
    if (std::memcmp(b, a, row) == 0)  // most rows are unchanged: memcmp is the fast path
      continue;
    if (min_y < 0)
      min_y = y;
    max_y = y;
    // Only columns outside the window found so far can widen it.
    int left = 0;
    while (left < min_x && b[left] == a[left])
      ++left;
    min_x = std::min(min_x, left);
    int right = width - 1;
    while (right > max_x && b[right] == a[right])
      --right;
    max_x = std::max(max_x, right);
  }
  if (min_y < 0)
    return w;
  w.x = min_x;
  w.y = min_y;
  w.width = max_x - min_x + 1;
  w.height = max_y - min_y + 1;
  return w;
}

}  // namespace v2x_perception
