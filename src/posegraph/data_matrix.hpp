#pragma once

// The pose graph's data matrix, with what its rounding bound needs. Internal to certreg::posegraph.

#include <Eigen/SparseCore>

#include "certreg/posegraph/pose_graph.hpp"

namespace certreg {

/// kValues: poseGraphDataMatrix. kMagnitudes: the sums of the terms' magnitudes, entry by entry.
/// kCounts: how many terms each entry sums. Each edge adds A Omega A^T (D = X A), a term a
/// product A_u Omega_cd A_v of three data values, so |M_exact - M| <= gamma_(count + 1)
/// magnitudes, entry by entry, M_exact the matrix of the data in exact arithmetic.
enum class DataMatrixTerms { kValues, kMagnitudes, kCounts };
Eigen::SparseMatrix<double> dataMatrixTerms(const PoseGraph& graph, DataMatrixTerms terms);

}  // namespace certreg
