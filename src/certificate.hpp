#pragma once

// The certificate's proved bounds (docs/certificate.md): a lower bound on the optimal cost f*
// from any multipliers, and an upper bound on the cost of a pose, both for the exact problem of
// the data, under IEEE arithmetic in double and long double.

#include <Eigen/Core>
#include <vector>

#include "certreg/quadratic_form.hpp"
#include "certreg/sdp_solver.hpp"

namespace certreg {

using Matrix13ld = Eigen::Matrix<long double, 13, 13>;

/// Whether Cholesky's factorisation in long double of G - diag(shift) runs to completion, where
/// `shift` covers its backward error (Demmel's bound, docs/certificate.md step 4): true proves
/// G - diag(shift_in) positive semidefinite for the `shift_in` given, enlarged by that bound.
/// G must be symmetric; only its lower triangle is read.
bool provedPositiveSemidefinite(const Matrix13ld& G,
                                const Eigen::Matrix<long double, 13, 1>& shift);

/// A lower bound on f* = min over rotations R and translations t of the exact cost, from
/// multipliers y of `constraints` (matrices on r~ = [vec(R); 1], each zero on rotations but the
/// last, the homogenisation r~_10^2 = 1), in M's units: gamma - max over rotations of
/// r~^T diag(sigma) r~, gamma = y.back(), for a sigma >= shift_estimate on r~'s entries for which
/// M - P(y) + diag(sigma) is proved PSD (P(y) = sum_k y_k A_k embedded in tau~'s indices;
/// docs/certificate.md steps 2 to 4). shift_estimate is about max(0, -lambda_min(Q - P(y))).
/// Minus infinity when no proof succeeds.
long double provedLowerBound(const QuadraticForm& form, const MarginalForm& marginal,
                             const std::vector<SparseSymmetricMatrix>& constraints,
                             const Eigen::VectorXd& y, long double shift_estimate);

/// An upper bound on the exact cost of the pose (R, t) (caller's frames): tau~^T M tau~ with the
/// form's error bound and the evaluation's rounding added.
long double provedCostUpperBound(const QuadraticForm& form, const Eigen::Matrix3d& R_target_source,
                                 const Eigen::Vector3d& t_target_source);

}  // namespace certreg
