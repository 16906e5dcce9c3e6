#pragma once

// Recovery of the rotation (eq. 17): candidates from the SDP's matrices, the cost of a rotation,
// and the search for a distinct rotation at the same cost. Internal to the library.

#include <Eigen/Core>
#include <optional>

#include "certreg/quadratic_form.hpp"

namespace certreg {

/// f(R) = r~^T Q r~.
double evaluate(const Matrix10d& Q, const Eigen::Matrix3d& R);
/// The same in extended precision.
long double evaluateExtended(const Matrix10d& Q, const Eigen::Matrix3d& R);

/// The rotation nearest a vector about proportional to r~ = [vec(R); 1]; empty when its last
/// entry is about zero.
std::optional<Eigen::Matrix3d> dehomogenise(const Vector10d& v);

/// The cheapest rotation at least a milliradian away from R_optimal that a local search from the
/// 24 rotations of the cube's symmetry group reaches; empty when every start returns to it.
std::optional<Eigen::Matrix3d> cheapestDistinctRotation(const Matrix10d& Q,
                                                        const Eigen::Matrix3d& R_optimal,
                                                        int refinement_iterations);

}  // namespace certreg
