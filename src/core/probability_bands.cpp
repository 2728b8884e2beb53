#include "v2x_perception/core/probability_bands.hpp"

// STL
#include <limits>

namespace v2x_perception
{
std::string ProbabilityBands::colourName(int8_t value)
{
  switch (value)
  {
    case kUnknown:
      return "teal-grey";
    case kFree:
      return "transparent";
    case kLow:
      return "blue";
    case kMedium:
      return "purple";
    case kHigh:
      return "red";
    case kCertain:
      return "pink";
    default:
      return "invalid";
  }
}

std::array<uint8_t, 4> ProbabilityBands::costmapRgba(int8_t value)
{
  if (value == 0)
    return { 0, 0, 0, 0 };
  if (value >= 1 && value <= 98)
  {
    const auto v = static_cast<uint8_t>((255 * value) / 100);
    return { v, 0, static_cast<uint8_t>(255 - v), 255 };
  }
  if (value == 99)
    return { 0, 255, 255, 255 };
  if (value == 100)
    return { 255, 0, 255, 255 };
  if (value == -1)
    return { 0x70, 0x89, 0x86, 255 };
  if (value > 100)
    return { 0, 255, 0, 255 };  // illegal positive values: green
  return { 255, static_cast<uint8_t>((255 * (static_cast<int>(static_cast<uint8_t>(value)) - 128)) / 126), 0, 255 };
}

float ProbabilityBands::lowerEdge(int8_t value)
{
  switch (value)
  {
    case kFree:
      return 0.0f;
    case kLow:
      return kLowerEdge;
    case kMedium:
      return kMediumEdge;
    case kHigh:
      return kHighEdge;
    case kCertain:
      return kCertainEdge;
    default:
      return std::numeric_limits<float>::quiet_NaN();
  }
}

float ProbabilityBands::centre(int8_t value)
{
  switch (value)
  {
    case kFree:
      return 0.0f;
    case kLow:
      return 0.5f * (kLowerEdge + kMediumEdge);
    case kMedium:
      return 0.5f * (kMediumEdge + kHighEdge);
    case kHigh:
      return 0.5f * (kHighEdge + kCertainEdge);
    case kCertain:
      return 0.5f * (kCertainEdge + 1.0f);
    default:
      return std::numeric_limits<float>::quiet_NaN();
  }
}

}  // namespace v2x_perception
