#pragma once

// The pose graph's data matrix, with what its rounding bound needs. Internal to certreg::posegraph.

#include <Eigen/SparseCore>

#include "certreg/posegraph/pose_graph.hpp"

namespace certreg {

/// Each edge adds A Omega A^T (D = X A), a term a product A_u Omega_cd A_v of three data values
/// computed in long double, so |M_exact - precise| <= gamma_(count + 2) magnitudes (long double's
/// gamma) and |M_exact - values| <= gamma_(count + 2) magnitudes (double's), entry by entry,
/// M_exact the matrix of the data in exact arithmetic.
struct DataMatrixTerms {
  Eigen::SparseMatrix<double> values;        ///< poseGraphDataMatrix
  Eigen::SparseMatrix<long double> precise;  ///< the same summed in long double
  Eigen::SparseMatrix<double> magnitudes;    ///< the sums of the terms' magnitudes
  Eigen::SparseMatrix<double> counts;        ///< how many terms each entry sums
};
DataMatrixTerms dataMatrixTerms(const PoseGraph& graph);

}  // namespace certreg
