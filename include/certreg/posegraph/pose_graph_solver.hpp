#pragma once

// The certified pose-graph solve: SE-Sync's semidefinite relaxation (Rosen et al., IJRR 2019,
// Problem 7) of the translation-marginalised problem, solved in low rank by a Riemannian
// staircase, its rotations rounded, and the optimum bounded below by a proof that
// M - diag(0, Lambda) + diag(0, sigma) is positive semidefinite (docs/posegraph.md).

#include <cstddef>
#include <string>
#include <vector>

#include "certreg/posegraph/pose_graph.hpp"

namespace certreg {

struct PoseGraphSettings {
  int initial_rank = 5;  ///< the staircase's first rank r (SE-Sync's d + 2)
  int max_rank = 10;     ///< the last rank it tries
  /// Stationarity at a rank: ||grad f(Y)|| at most this times ||Q||_F.
  double gradient_tolerance = 1e-10;
  int max_iterations = 500;  ///< trust-region iterations a rank
  /// Certified when cost - lower_bound <= certify_relative_gap cost, or at most
  /// certify_absolute_gap ||Q||_F (Q the translation-marginalised form), which decides when the
  /// cost is small against the data's scale.
  double certify_relative_gap = 1e-6;
  double certify_absolute_gap = 1e-10;
  /// Graphs of at most this many poses are solved dense (Q formed, its eigenvalues computed);
  /// larger ones sparse (Q applied through CHOLMOD's factor of M_tt, the staircase's test a
  /// factorisation, its escape by Lanczos). 25 is the crossover measured on loops and grids
  /// (bench/posegraph_bench.cpp).
  std::size_t dense_max_poses = 25;
};

enum class PoseGraphStatus {
  kCertified,     ///< globally optimal within the gap, proved
  kNotCertified,  ///< the best poses found; the proved bound does not close the gap
  kInvalidInput,  ///< poseGraphError
};
const char* toString(PoseGraphStatus status);

struct PoseGraphResult {
  PoseGraphStatus status = PoseGraphStatus::kInvalidInput;
  std::vector<Pose> poses;   ///< T_world_i, pose 0 at the identity
  double cost = 0.0;         ///< of the poses, poseGraphCost
  double lower_bound = 0.0;  ///< proved: no poses cost less
  double absolute_gap = 0.0;
  double relative_gap = 0.0;  ///< absolute_gap / cost; 0 when both vanish
  /// lambda_min(Q - Lambda) at the staircase's solution (dense), or -tol where the sparse test
  /// showed Q - Lambda >= -tol I without computing it (docs/posegraph.md).
  double min_eigenvalue = 0.0;
  int rank = 0;        ///< the staircase's last rank
  int iterations = 0;  ///< trust-region iterations over all ranks
  double solve_time_us = 0.0;
  std::string reason;  ///< why the status is not certified

  bool certified() const { return status == PoseGraphStatus::kCertified; }
};

PoseGraphResult solvePoseGraph(const PoseGraph& graph, const PoseGraphSettings& settings = {});

}  // namespace certreg
