#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include <Eigen/Dense>

#include "v2x_perception/core/constant_velocity_filter.hpp"

using namespace v2x_perception;

TEST(ConstantVelocityFilter, convergesOnNoisyConstantVelocity)
{
  std::mt19937 rng(42);
  std::normal_distribution<double> noise(0.0, 0.03);
  const Eigen::Vector2d v_true(0.3, -0.8), p0(2.0, 1.0);
  const Eigen::Matrix2d r = 0.03 * 0.03 * Eigen::Matrix2d::Identity();
  ConstantVelocityFilter f(p0, r, 1.0, 0.0);
  const double dt = 0.2;
  for (int k = 1; k <= 150; ++k)
  {
    const double t = k * dt;
    f.predict(t, 1e-4);  // nearly constant velocity: steady-state sigma_v ~ 0.013 m/s
    f.update(p0 + v_true * t + Eigen::Vector2d(noise(rng), noise(rng)), r);
  }
  EXPECT_NEAR(f.velocity().x(), v_true.x(), 0.04);
  EXPECT_NEAR(f.velocity().y(), v_true.y(), 0.04);
  EXPECT_NEAR(f.speed(), v_true.norm(), 0.04);
  EXPECT_NEAR(f.heading(), std::atan2(v_true.y(), v_true.x()), 0.06);
  // Consistent: the errors lie within 3 sigma of the filter's own covariance.
  const Eigen::Vector2d err = f.velocity() - v_true;
  EXPECT_LT(err.dot(f.velocityCovariance().inverse() * err), 11.8);  // chi^2 2 dof, 99.7 %
  EXPECT_LT(std::sqrt(f.speedVariance()), 0.025);
  EXPECT_LT(std::sqrt(f.headingVariance()), 0.1);
}

TEST(ConstantVelocityFilter, predictionGrowsCovarianceAndMovesState)
{
  ConstantVelocityFilter f(Eigen::Vector2d(0, 0), 0.01 * Eigen::Matrix2d::Identity(), 0.5, 1.0);
  const double before = f.positionCovariance().trace();
  f.predict(3.0, 0.1);
  EXPECT_GT(f.positionCovariance().trace(), before + 2 * 0.25 * 4.0 - 1e-9);  // velocity prior * dt^2
  EXPECT_DOUBLE_EQ(f.stamp(), 3.0);
  f.predict(2.0, 0.1);  // older stamp: ignored
  EXPECT_DOUBLE_EQ(f.stamp(), 3.0);
  // Covariance stays symmetric positive definite through updates.
  f.update(Eigen::Vector2d(0.1, 0.0), 1e-4 * Eigen::Matrix2d::Identity());
  Eigen::SelfAdjointEigenSolver<ConstantVelocityFilter::Matrix4> es(f.covariance());
  EXPECT_GT(es.eigenvalues().minCoeff(), 0.0);
  EXPECT_TRUE(f.covariance().isApprox(f.covariance().transpose()));
}

TEST(ConstantVelocityFilter, mahalanobisGrowsWithDistance)
{
  ConstantVelocityFilter f(Eigen::Vector2d(1, 1), 0.04 * Eigen::Matrix2d::Identity(), 0.5, 0.0);
  const Eigen::Matrix2d r = 0.01 * Eigen::Matrix2d::Identity();
  EXPECT_NEAR(f.mahalanobis2(Eigen::Vector2d(1, 1), r), 0.0, 1e-12);
  EXPECT_NEAR(f.mahalanobis2(Eigen::Vector2d(1.5, 1), r), 0.25 / 0.05, 1e-9);
  EXPECT_GT(f.mahalanobis2(Eigen::Vector2d(3, 1), r), f.mahalanobis2(Eigen::Vector2d(2, 1), r));
}
