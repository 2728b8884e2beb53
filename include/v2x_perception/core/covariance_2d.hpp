#pragma once

// STL
#include <algorithm>
#include <cmath>

// Eigen
#include <Eigen/Core>

namespace v2x_perception
{
/*! Largest eigenvalue of a symmetric 2x2 (closed form; the mean of the off-diagonal is used). */
inline double largestEigenvalue(const Eigen::Matrix2d& m)
{
  const double a = m(0, 0), d = m(1, 1), b = 0.5 * (m(0, 1) + m(1, 0));
  return 0.5 * (a + d) + std::sqrt(0.25 * (a - d) * (a - d) + b * b);
}

}  // namespace v2x_perception
