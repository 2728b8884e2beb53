#include "v2x_perception/core/constant_velocity_filter.hpp"

// STL
#include <cmath>
#include <limits>

// Eigen
#include <Eigen/Dense>

namespace v2x_perception
{
ConstantVelocityFilter::ConstantVelocityFilter(const Eigen::Vector2d& position_m,
                                               const Eigen::Matrix2d& position_covariance_m2,
                                               double velocity_std_mps, double stamp_s)
  : stamp_s_(stamp_s)
{
  x_ << position_m, 0.0, 0.0;
  p_.setZero();
  p_.topLeftCorner<2, 2>() = position_covariance_m2;
  p_.bottomRightCorner<2, 2>() = velocity_std_mps * velocity_std_mps * Eigen::Matrix2d::Identity();
}

ConstantVelocityFilter ConstantVelocityFilter::fromTwoPoints(const Eigen::Vector2d& p0, const Eigen::Matrix2d& r0,
                                                             double t0, const Eigen::Vector2d& p1,
                                                             const Eigen::Matrix2d& r1, double t1)
{
  const double dt = t1 - t0;
  ConstantVelocityFilter f(p1, r1, 1.0, t1);
  f.x_.tail<2>() = (p1 - p0) / dt;
  // v = (p1 - p0) / dt: cov(p1, v) = R1 / dt, cov(v) = (R0 + R1) / dt^2.
  f.p_.topRightCorner<2, 2>() = r1 / dt;
  f.p_.bottomLeftCorner<2, 2>() = r1 / dt;
  f.p_.bottomRightCorner<2, 2>() = (r0 + r1) / (dt * dt);
  return f;
}

void ConstantVelocityFilter::predict(double stamp_s, double q)
{
  const double dt = stamp_s - stamp_s_;
  if (!(dt > 0.0))
    return;
  Matrix4 f = Matrix4::Identity();
  f(0, 2) = f(1, 3) = dt;
  Matrix4 qm = Matrix4::Zero();
  const double d3 = q * dt * dt * dt / 3.0, d2 = q * dt * dt / 2.0, d1 = q * dt;
  qm(0, 0) = qm(1, 1) = d3;
  qm(0, 2) = qm(2, 0) = qm(1, 3) = qm(3, 1) = d2;
  qm(2, 2) = qm(3, 3) = d1;
  x_ = f * x_;
  p_ = f * p_ * f.transpose() + qm;
  stamp_s_ = stamp_s;
}

double ConstantVelocityFilter::mahalanobis2(const Eigen::Vector2d& z, const Eigen::Matrix2d& r) const
{
  const Eigen::Vector2d nu = z - position();
  const Eigen::Matrix2d s = positionCovariance() + r;
  return nu.dot(s.ldlt().solve(nu));
}

void ConstantVelocityFilter::update(const Eigen::Vector2d& z, const Eigen::Matrix2d& r)
{
  Eigen::Matrix<double, 2, 4> h = Eigen::Matrix<double, 2, 4>::Zero();
  h(0, 0) = h(1, 1) = 1.0;
  const Eigen::Matrix2d s = h * p_ * h.transpose() + r;
  const Eigen::Matrix<double, 4, 2> k = p_ * h.transpose() * s.inverse();
  x_ += k * (z - h * x_);
  const Matrix4 i_kh = Matrix4::Identity() - k * h;
  p_ = i_kh * p_ * i_kh.transpose() + k * r * k.transpose();
  p_ = 0.5 * (p_ + p_.transpose());
}

double ConstantVelocityFilter::heading() const
{
  return speed() > 0.0 ? std::atan2(x_(3), x_(2)) : 0.0;
}

double ConstantVelocityFilter::speedVariance() const
{
  const double s = speed();
  if (!(s > 0.0))
    return velocityCovariance().trace() / 2.0;
  const Eigen::Vector2d j = velocity() / s;
  return j.dot(velocityCovariance() * j);
}

double ConstantVelocityFilter::headingVariance() const
{
  const double s2 = velocity().squaredNorm();
  if (!(s2 > 0.0))
    return std::numeric_limits<double>::infinity();
  const Eigen::Vector2d j(-x_(3) / s2, x_(2) / s2);
  return j.dot(velocityCovariance() * j);
}

}  // namespace v2x_perception
