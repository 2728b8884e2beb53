#pragma once

// STL
#include <cmath>

namespace v2x_perception
{
/*! p lies in the open interval (0, 1), where log-odds are finite. */
inline bool isOpenProbability(double p) { return p > 0.0 && p < 1.0; }

/*! log(p / (1 - p)); p must lie in (0, 1). */
inline double logOdds(double p) { return std::log(p / (1.0 - p)); }

/*! Inverse of logOdds(). */
inline double probability(double l) { return 1.0 / (1.0 + std::exp(-l)); }
inline float probability(float l) { return 1.0f / (1.0f + std::exp(-l)); }

}  // namespace v2x_perception
