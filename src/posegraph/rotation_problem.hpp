#pragma once

// The translations eliminated: cost(R) = tr(R Q R^T) over the rotations R = [R_0 ... R_(n-1)]
// (3 x 3n), Q = M_RR - M_Rt M_tt^-1 M_tR the Schur complement of the translations' block with
// t_0 = 0 fixing the common translation (SE-Sync eq. 20), as the staircase uses it: products
// with Q, the chordal start, the test of the multipliers, the poses. Dense (Q formed) for small
// graphs; sparse (M_tt factored by CHOLMOD, Q never formed) for large ones. Internal to
// certreg::posegraph.

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <memory>
#include <vector>

#include "certreg/posegraph/pose_graph.hpp"

namespace certreg {

/// Whether Q - Lambda >= -tolerance I, Lambda = blockdiag(Lambda_i).
struct MultiplierTest {
  bool positive_semidefinite = false;
  /// lambda_min(Q - Lambda); -tolerance where the sparse test passed without computing it.
  double min_eigenvalue = 0.0;
  Eigen::VectorXd direction;  ///< when the test fails: a unit eigenvector of min_eigenvalue
};

class RotationProblem {
 public:
  virtual ~RotationProblem() = default;
  virtual Eigen::Index poseCount() const = 0;
  /// ||Q||_F, or (sparse) its upper bound ||M_RR||_F (M_RR >= Q >= 0).
  virtual double scale() const = 0;
  /// Y Q for Y r x 3n.
  virtual Eigen::MatrixXd times(const Eigen::MatrixXd& Y) const = 0;
  /// V P, P symmetric positive definite approximating Q^+ up to scale (the truncated CG's
  /// preconditioner); the identity unless overridden.
  virtual Eigen::MatrixXd precondition(const Eigen::MatrixXd& V) const { return V; }
  /// The minimiser of tr(R Q R^T) with R_0 = I and the other blocks free (3 x 3n); not
  /// finite where that is not unique.
  virtual Eigen::MatrixXd chordalSolution() const = 0;
  virtual MultiplierTest testMultipliers(const std::vector<Eigen::Matrix3d>& Lambda,
                                         double tolerance) const = 0;
  /// The optimal translations of poses 1 to n - 1 for rotations R (3 x 3n), row k - 1 pose k's:
  /// -(M_tt^-1 M_tR R^T).
  virtual Eigen::MatrixXd translations(const Eigen::MatrixXd& R) const = 0;
  /// The poses of rotations (3 x 3n) with their optimal translations, pose 0's at zero.
  std::vector<Pose> poses(const Eigen::MatrixXd& R) const;
};

inline std::vector<Pose> RotationProblem::poses(const Eigen::MatrixXd& R) const {
  const Eigen::Index n = R.cols() / 3;
  std::vector<Pose> poses(static_cast<std::size_t>(n));
  const Eigen::MatrixXd optimal = translations(R);  // (n - 1) x 3
  for (Eigen::Index k = 0; k < n; ++k) {
    Pose& pose = poses[static_cast<std::size_t>(k)];
    pose.R = R.middleCols<3>(3 * k);
    if (k > 0) pose.t = optimal.row(k - 1).transpose();
  }
  return poses;
}

/// From the data matrix M (4n x 4n, poseGraphDataMatrix); null when M_tt is not positive
/// definite (the translations not determined).
std::unique_ptr<RotationProblem> denseRotationProblem(const Eigen::SparseMatrix<double>& M,
                                                      Eigen::Index pose_count);
/// The same from the graph and its data matrix M.
std::unique_ptr<RotationProblem> sparseRotationProblem(const PoseGraph& graph,
                                                       const Eigen::SparseMatrix<double>& M);

}  // namespace certreg
