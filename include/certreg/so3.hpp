#pragma once

#include <Eigen/Core>

namespace certreg {

/// Skew-symmetric matrix [w]x with [w]x v = w x v.
Eigen::Matrix3d skew(const Eigen::Vector3d& w);

/// Exponential map of so(3) (Rodrigues).
Eigen::Matrix3d expSO3(const Eigen::Vector3d& w);

/// Closest rotation in Frobenius norm (SVD with the determinant sign fixed).
Eigen::Matrix3d projectToSO3(const Eigen::Matrix3d& A);

/// Geodesic distance between two rotations, in radians, in [0, pi].
double geodesicAngle(const Eigen::Matrix3d& R_a, const Eigen::Matrix3d& R_b);

}  // namespace certreg
