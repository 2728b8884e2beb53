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

}  // namespace v2x_perception
