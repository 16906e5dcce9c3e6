#pragma once

// The pose graph's data matrix, with what its rounding bound needs. Internal to certreg::posegraph.

#include <Eigen/SparseCore>

#include "certreg/posegraph/pose_graph.hpp"

namespace certreg {

/// Each edge adds A Omega A^T (D = X A), a term a product A_u Omega_cd A_v of three data values,
/// and each point pair w a a^T (its residual X a), a term w a_u a_v, computed in long double, so
/// |M_exact - precise| <= gamma_(max_count + 2) magnitudes (long double's gamma), entry by entry,
/// M_exact the matrix of the data in exact arithmetic, and values = precise rounded to double.
struct DataMatrixTerms {
  Eigen::SparseMatrix<double> values;           ///< poseGraphDataMatrix
  Eigen::SparseMatrix<long double> precise;     ///< summed in long double
  Eigen::SparseMatrix<long double> magnitudes;  ///< the sums of the terms' magnitudes
  std::size_t max_count = 0;                    ///< at least the number of terms any entry sums
};
DataMatrixTerms dataMatrixTerms(const PoseGraph& graph);

}  // namespace certreg
