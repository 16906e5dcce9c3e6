#pragma once

// Local search on SO(3) for the rotation's cost f(R) = r~^T Q r~ (eq. 10): the refinement of the
// recovered rotation, and the local baselines of the evaluation.

#include <Eigen/Core>
#include <optional>

#include "certreg/quadratic_form.hpp"

namespace certreg {

/// Newton's method on SO(3) for f(R) = r~^T Q r~ from R_initial: a local minimiser.
Eigen::Matrix3d refineRotation(const Matrix10d& Q, const Eigen::Matrix3d& R_initial,
                               int max_iterations);

/// The linear solution a practitioner starts from: the unconstrained minimiser of r~^T Q r~ over
/// r in R^9, projected onto SO(3). Empty when it is not finite.
std::optional<Eigen::Matrix3d> linearRotation(const Matrix10d& Q);

}  // namespace certreg
