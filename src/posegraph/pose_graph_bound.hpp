#pragma once

// The pose graph's proved bounds (docs/posegraph.md). Internal to certreg::posegraph.

#include <Eigen/Core>
#include <vector>

#include "certreg/posegraph/pose_graph.hpp"
#include "data_matrix.hpp"

namespace certreg {

/// A lower bound on the cost of every set of poses, for the graph's data in exact arithmetic:
/// tr(Lambda) - 3n sigma once K = M - diag(0, Lambda) + diag(0, sigma I) (pose 0's translation
/// dropped) is proved positive semidefinite by a Cholesky factorisation, less
/// the allowances for the roundings of M, of K and of the factorisation (CHOLMOD's, its error
/// bounded from the factor it computed). sigma starts
/// from shift_estimate (about -lambda_min(Q - Lambda), 0 when that is PSD) and grows over a few
/// tries; -infinity when none proves it.
long double provedPoseGraphBound(const DataMatrixTerms& M,
                                 const std::vector<Eigen::Matrix3d>& Lambda,
                                 long double shift_estimate);

/// An upper bound on the cost of the poses in exact arithmetic (summed in long double).
long double provedPoseGraphCost(const PoseGraph& graph, const std::vector<Pose>& poses);

}  // namespace certreg
