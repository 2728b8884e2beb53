#pragma once

// Eigen
#include <Eigen/Core>

namespace v2x_perception
{
/*!
 * Constant-velocity Kalman filter in the plane: state (x, y, vx, vy) [m, m/s], measurement =
 * position with its covariance. Process noise: continuous white acceleration of power spectral
 * density q [m^2/s^3] per axis, Q = q [[dt^3/3, dt^2/2], [dt^2/2, dt]] (full rank, unlike the
 * piecewise-constant model, so a filter never becomes overconfident in one direction).
 */
class ConstantVelocityFilter
{
public:
  using Vector4 = Eigen::Matrix<double, 4, 1>;
  using Matrix4 = Eigen::Matrix<double, 4, 4>;

  /*!
   * @param position_m first measured position; @param position_covariance_m2 its covariance.
   * @param velocity_std_mps prior standard deviation of each velocity component (velocity 0).
   * @param stamp_s time of the measurement [s].
   */
  ConstantVelocityFilter(const Eigen::Vector2d& position_m, const Eigen::Matrix2d& position_covariance_m2,
                         double velocity_std_mps, double stamp_s);

  /*!
   * Two-point initialisation: the state at the second of two position measurements, the velocity
   * their difference over the time between them (covariance from both measurements').
   * @pre stamp1_s > stamp0_s.
   */
  static ConstantVelocityFilter fromTwoPoints(const Eigen::Vector2d& p0_m, const Eigen::Matrix2d& r0_m2,
                                              double stamp0_s, const Eigen::Vector2d& p1_m,
                                              const Eigen::Matrix2d& r1_m2, double stamp1_s);

  /*! Propagates to stamp_s (no-op for stamps not after the current one). */
  void predict(double stamp_s, double white_acceleration_psd_m2ps3);
  /*! Squared Mahalanobis distance of a position measurement (after predict()). */
  double mahalanobis2(const Eigen::Vector2d& z_m, const Eigen::Matrix2d& r_m2) const;
  /*! Kalman update with a position measurement (Joseph form, stays symmetric positive definite). */
  void update(const Eigen::Vector2d& z_m, const Eigen::Matrix2d& r_m2);

  const Vector4& state() const { return x_; }
  const Matrix4& covariance() const { return p_; }
  double stamp() const { return stamp_s_; }
  Eigen::Vector2d position() const { return x_.head<2>(); }
  Eigen::Vector2d velocity() const { return x_.tail<2>(); }
  Eigen::Matrix2d positionCovariance() const { return p_.topLeftCorner<2, 2>(); }
  Eigen::Matrix2d velocityCovariance() const { return p_.bottomRightCorner<2, 2>(); }

  double speed() const { return velocity().norm(); }
  /*! Direction of motion [rad], counter-clockwise from x; 0 when standing still. */
  double heading() const;
  /*! First-order (Jacobian) variances of speed [m^2/s^2] and heading [rad^2]. */
  double speedVariance() const;
  double headingVariance() const;

private:
  Vector4 x_;
  Matrix4 p_;
  double stamp_s_;
};

}  // namespace v2x_perception
