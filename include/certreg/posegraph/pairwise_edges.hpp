#pragma once

// Pose-graph edges from certified pairwise registrations (multi-view registration).

#include <Eigen/Core>
#include <cstddef>

#include "certreg/posegraph/pose_graph.hpp"
#include "certreg/quadratic_form.hpp"
#include "certreg/registration.hpp"

namespace certreg {

/// Omega (4 x 4, PSD) of a pairwise form: the Hessian H of its cost in [vec(R); t] (the
/// caller's frames) projected onto Omega kron I_3, Omega_cd = (1/3) sum_a H_(3c+a, 3d+a) (the
/// partial trace over the three rows, which keeps H's semidefiniteness). For point-to-point
/// terms H is exactly Omega kron I_3, Omega = sum w [x; 1] [x; 1]^T. An edge weighted by it
/// costs what the pairwise cost rises by away from its optimum, to second order, up to the
/// part H has outside Omega kron I_3.
Eigen::Matrix4d pairwiseWeightMatrix(const QuadraticForm& form);

/// The edge of a pairwise registration of scan `source` onto scan `target` (the poses of the
/// graph): T_ij = result's T_target_source, i = target, j = source, Omega of the form.
PoseGraphEdge pairwiseEdge(std::size_t target, std::size_t source, const RegistrationResult& result,
                           const QuadraticForm& form);

}  // namespace certreg
