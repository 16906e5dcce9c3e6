#pragma once

// Recovery's steps above the primitives of recovery.hpp (Alg. 2): the rotation and its estimated
// bound from an SDP solution or from a warm start, and the search for a tied rotation. Internal
// to the library; the certificate proves its own bound (certificate.hpp).

#include <Eigen/Core>
#include <limits>

#include "certreg/registration.hpp"
#include "dual_bound.hpp"

namespace certreg {

/// A rotation, its cost f(R) for the normalised Q, and the best estimated bound found for it.
struct Recovered {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  long double cost = std::numeric_limits<long double>::infinity();
  Bound bound;
};

/// Whether the estimated bound would certify the cost, in the normalised units (it decides how
/// far recovery and the uniqueness search go; the certificate itself is proved).
bool estimateCertifies(long double cost, const Bound& bound, const RegistrationSettings& settings);

/// Recovery (eq. 17): the null vector of Z*, dehomogenised, projected onto SO(3) and refined
/// locally, with the multipliers polished for it; when that does not certify, the leading
/// eigenvector of X* (the same at a tight optimum), else the linear solution and the identity,
/// and the solver's own multipliers as well.
Recovered recoverRotation(const Matrix10d& Q, const SdpProblem& problem,
                          const SdpSolution& solution, const RegistrationSettings& settings);

/// The warm start: the rotation R_start refined locally for Q, with the multipliers y_start
/// (normalised for Q) polished for it.
Recovered warmRotation(const Matrix10d& Q, const SdpProblem& problem,
                       const Eigen::Matrix3d& R_start, const Eigen::VectorXd& y_start,
                       const RegistrationSettings& settings);

enum class Uniqueness { kUnique, kSecondNullDirection, kTiedRotation };

/// Not unique: another rotation reaches the optimal cost within the certificate's tolerance.
/// Searched for when Z has a second null direction (alone not enough: strict complementarity
/// may fail at a unique optimum, and noise-free problems have many), and when the bound does
/// not certify: at two tied minima Z* has two null directions, but an SDP solved to 1e-9 may
/// leave the second eigenvalue above the tolerance. When the search finds a cheaper rotation
/// instead (a loose relaxation), that one becomes the pose, and the search runs once more around
/// it: the pose's own tied twin decides uniqueness, not the dearer rotation it replaced. Of two
/// tied rotations the pose is the cheaper. No search, kUnique, when the estimate certifies and
/// the second eigenvalue is clear of zero.
Uniqueness checkUniqueness(const Matrix10d& Q, const RegistrationSettings& settings,
                           Recovered& recovered);

}  // namespace certreg
