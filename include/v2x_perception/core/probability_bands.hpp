#pragma once

// STL
#include <array>
#include <cstdint>
#include <string>

namespace v2x_perception
{
/*!
 * The paper's Table 1: occupancy probability -> exported grid value -> rviz costmap colour.
 *
 * | probability   | value | costmap colour |
 * |---------------|-------|----------------|
 * | unknown       |  -1   | teal-grey      |
 * | [0,    0.1)   |   0   | transparent    |  (free; -1 when free_as_unknown, as Table 1 prints it)
 * | [0.1,  0.2)   |  20   | blue           |
 * | [0.2,  0.4)   |  40   | purple         |
 * | [0.4,  0.75)  |  70   | red            |
 * | [0.75, 1.0]   | 100   | pink (magenta) |
 *
 * Lower band edges are inclusive, so exactly 0.1 is already band 20 and exactly 0.75 is 100.
 */
class ProbabilityBands
{
public:
  static constexpr int8_t kUnknown = -1;
  static constexpr int8_t kFree = 0;
  static constexpr int8_t kLow = 20;
  static constexpr int8_t kMedium = 40;
  static constexpr int8_t kHigh = 70;
  static constexpr int8_t kCertain = 100;

  static constexpr float kLowerEdge = 0.1f;
  static constexpr float kMediumEdge = 0.2f;
  static constexpr float kHighEdge = 0.4f;
  static constexpr float kCertainEdge = 0.75f;

  /*!
   * @param free_as_unknown export cells below 0.1 as -1 (exactly as Table 1) instead of 0.
   */
  explicit ProbabilityBands(bool free_as_unknown = false) : free_value_(free_as_unknown ? kUnknown : kFree)
  {
  }

  /*!
   * Band value of an occupancy probability. NaN (never observed) maps to -1; values outside
   * [0, 1] are clamped first.
   */
  int8_t quantize(float probability) const
  {
    if (!(probability == probability))  // NaN
      return kUnknown;
    if (probability >= kCertainEdge)
      return kCertain;
    if (probability >= kHighEdge)
      return kHigh;
    if (probability >= kMediumEdge)
      return kMedium;
    if (probability >= kLowerEdge)
      return kLow;
    return free_value_;
  }

  /*!
   * Band value of a grid cell given in percent (nav_msgs/OccupancyGrid convention: 0..100,
   * negative = unknown).
   */
  int8_t quantizePercent(int8_t percent) const
  {
    if (percent < 0)
      return kUnknown;
    return quantize(static_cast<float>(percent) / 100.0f);
  }

  /*!
   * The rviz costmap colour scheme's name for an exported value ("blue", "purple", "red",
   * "pink", "transparent" for 0, "teal-grey" for -1); "invalid" for anything else.
   */
  static std::string colourName(int8_t value);

  /*!
   * RGBA (0..255) that rviz's costmap scheme draws for a grid value (rviz map_display's
   * palette): 1..98 blend blue -> red, 99 cyan, 100 magenta, -1 teal-grey, 0 transparent.
   * Used to colour 3D voxels like the 2D grids.
   */
  static std::array<uint8_t, 4> costmapRgba(int8_t value);

  /*! Lower probability edge of a band value (0 for free, NaN for unknown or invalid). */
  static float lowerEdge(int8_t value);

  /*!
   * What a band value stands for when it is read back as a probability: the centre of its band
   * (20 -> 0.15, 40 -> 0.3, 70 -> 0.575, 100 -> 0.875), 0 -> 0, NaN for -1 or anything else.
   */
  static float centre(int8_t value);

private:
  int8_t free_value_;
};

}  // namespace v2x_perception
