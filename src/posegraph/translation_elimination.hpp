#pragma once

// The translations eliminated from the data matrix: cost(R) = tr(R Q R^T) over the rotations
// R = [R_0 ... R_(n-1)] (3 x 3n), with t_0 = 0 fixing the common translation (SE-Sync eq. 20).
// Internal to certreg::posegraph.

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <vector>

#include "certreg/posegraph/pose_graph.hpp"

namespace certreg {

struct RotationForm {
  Eigen::MatrixXd Q;  ///< 3n x 3n, symmetric positive semidefinite
  /// M_tt^-1 M_tR over the translations of poses 1 to n - 1: their optimal values are
  /// -(translation_map R^T), row k - 1 for pose k.
  Eigen::MatrixXd translation_map;
  bool valid = false;  ///< M_tt positive definite (the translations connected)
};

/// The Schur complement of the translations' block (pose 0's dropped) in M (4n x 4n).
RotationForm eliminateTranslations(const Eigen::SparseMatrix<double>& M, Eigen::Index pose_count);

/// The poses of rotations (3 x 3n) with their optimal translations, pose 0's at zero.
std::vector<Pose> posesOf(const RotationForm& form, const Eigen::MatrixXd& R);

}  // namespace certreg
