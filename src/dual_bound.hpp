#pragma once

// The dual bound from multipliers, estimated to rank candidates, and the multipliers polished for
// a rotation (notes sec. 3). Internal to the library; the certificate proves its own bound
// (certificate.hpp).

#include <Eigen/Core>
#include <limits>
#include <vector>

#include "certreg/quadratic_form.hpp"
#include "certreg/sdp_solver.hpp"

namespace certreg {

// The bound gamma + 4 min(0, lambda_min(Z)) of some multipliers y, estimated: f(R) = gamma +
// r~^T Z r~ for every rotation, since ||r~||^2 = 4 (notes sec. 3); Z formed in extended
// precision, its spectrum computed in double. It ranks candidates; the certificate proves its
// own bound from the chosen y (provedLowerBound).
struct Bound {
  long double value = -std::numeric_limits<long double>::infinity();
  long double min_eigenvalue = 0.0L;
  long double second_eigenvalue = 0.0L;
  Eigen::VectorXd y;
};

/// The bound of multipliers y of `problem` for the normalised Q.
Bound estimatedBound(const Matrix10d& Q, const SdpProblem& problem, const Eigen::VectorXd& y);

// Dual polishing (notes sec. 3): the least-norm correction of the multipliers that puts r~ in
// the null space of Z(y), i.e. sum_k y_k A_k r~ = Q r~, so that gamma = f(R). Directions u
// (orthogonal to r~) along which Z is already about singular keep their Rayleigh quotient,
// u^T dZ u = 0, so that the correction does not push them negative.
Eigen::VectorXd polishMultipliers(const Matrix10d& Q, const SdpProblem& problem,
                                  const Eigen::VectorXd& y, const Vector10d& r,
                                  const std::vector<Vector10d>& near_null);

}  // namespace certreg
