#pragma once

// The rank-restricted relaxation min tr(Y Q Y^T) over Y = [Y_0 ... Y_(n-1)], Y_i in St(3, r)
// (r x 3, orthonormal columns), by a Riemannian trust region with truncated conjugate
// gradients (Absil et al., 2007), climbed rank by rank until Q - Lambda(Y) is positive
// semidefinite (the Riemannian staircase, SE-Sync Algorithm 1). Internal to certreg::posegraph.

#include <Eigen/Core>
#include <vector>

#include "rotation_problem.hpp"

namespace certreg {

struct StaircaseSettings {
  int initial_rank = 5;
  int max_rank = 10;
  int max_iterations = 500;          ///< trust-region iterations a rank
  double gradient_tolerance = 1e-9;  ///< on ||grad f||, absolute
  /// Changes of f below this are rounding noise (products with Q cancel terms of M_RR's size):
  /// a step that predicts less is taken unless it raises f by more.
  double cost_resolution = 0.0;
  /// Q - Lambda counts as PSD down to -(eigenvalue_tolerance + eigenvalue_tolerance_per_cost
  /// f(Y)).
  double eigenvalue_tolerance = 0.0;
  double eigenvalue_tolerance_per_cost = 0.0;
};

struct StaircaseSolution {
  Eigen::MatrixXd Y;  ///< r x 3n
  /// Lambda_i = sym(Y_i^T (Y Q)_i), the multipliers of Z_ii = I at Y (SE-Sync eq. 25).
  std::vector<Eigen::Matrix3d> Lambda;
  double min_eigenvalue = 0.0;  ///< of Q - Lambda (MultiplierTest)
  int rank = 0;
  int iterations = 0;
  bool converged = false;  ///< stationary at the last rank, Q - Lambda PSD within the tolerance
};

/// Chordal initial rotations: tr(R Q R^T) minimised with R_0 = I and the others free, each
/// block projected onto SO(3). 3 x 3n.
Eigen::MatrixXd chordalRotations(const RotationProblem& problem);

StaircaseSolution riemannianStaircase(const RotationProblem& problem,
                                      const Eigen::MatrixXd& R_start,
                                      const StaircaseSettings& settings);

/// Rotations from a low-rank solution (SE-Sync Algorithm 2): the three leading rows of its SVD,
/// the handedness most blocks have, each block projected onto SO(3), then rotated so that
/// block 0 is the identity. 3 x 3n.
Eigen::MatrixXd roundToRotations(const Eigen::MatrixXd& Y);

/// The multipliers Lambda_i = sym(Y_i^T (Y Q)_i).
std::vector<Eigen::Matrix3d> multiplierBlocks(const RotationProblem& problem,
                                              const Eigen::MatrixXd& Y);

/// Descends from R (3 x 3n, rotations) at rank 3, staying in SO(3)^n: the refinement of
/// rounded rotations.
Eigen::MatrixXd refineRotations(const RotationProblem& problem, const Eigen::MatrixXd& R,
                                const StaircaseSettings& settings, int& iterations);

}  // namespace certreg
