#pragma once

// Small SDPs with known optima, for the solver's tests.

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

#include "certreg/sdp_solver.hpp"

namespace certreg::test {

inline SparseSymmetricMatrix single(int row, int col, double value) {
  SparseSymmetricMatrix A;
  A.entries.push_back({std::min(row, col), std::max(row, col), value});
  return A;
}

// Lovasz theta: max <J, X> s.t. trace X = 1, X_ij = 0 on the edges; as min <-J, X>.
inline SdpProblem lovaszTheta(int n, const std::vector<std::pair<int, int>>& edges) {
  SdpProblem problem;
  problem.C = -Eigen::MatrixXd::Ones(n, n);
  SparseSymmetricMatrix trace;
  for (int i = 0; i < n; ++i) trace.entries.push_back({i, i, 1.0});
  problem.A.push_back(trace);
  for (const auto& [i, j] : edges) problem.A.push_back(single(i, j, 1.0));
  problem.b = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(problem.A.size()));
  problem.b(0) = 1.0;
  return problem;
}

// Max-cut relaxation: max <L / 4, X> s.t. diag X = 1; as min <-L / 4, X>.
inline SdpProblem maxCut(int n, const std::vector<std::pair<int, int>>& edges) {
  SdpProblem problem;
  Eigen::MatrixXd L = Eigen::MatrixXd::Zero(n, n);
  for (const auto& [i, j] : edges) {
    L(i, i) += 1.0;
    L(j, j) += 1.0;
    L(i, j) -= 1.0;
    L(j, i) -= 1.0;
  }
  problem.C = -L / 4.0;
  for (int i = 0; i < n; ++i) problem.A.push_back(single(i, i, 1.0));
  problem.b = Eigen::VectorXd::Ones(n);
  return problem;
}

inline std::vector<std::pair<int, int>> cycle(int n) {
  std::vector<std::pair<int, int>> edges;
  edges.reserve(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) edges.emplace_back(i, (i + 1) % n);
  return edges;
}

inline std::vector<std::pair<int, int>> complete(int n) {
  std::vector<std::pair<int, int>> edges;
  for (int i = 0; i < n; ++i) {
    for (int j = i + 1; j < n; ++j) edges.emplace_back(i, j);
  }
  return edges;
}

// The solver reaches `optimum` within 1e-8 (relative), feasible within 1e-9.
inline void expectOptimal(const SdpProblem& problem, double optimum,
                          SdpKernels kernels = SdpKernels::kFastest) {
  SdpSettings settings;
  settings.kernels = kernels;
  SdpSolver solver(settings);
  const SdpSolution solution = solver.solve(problem);
  ASSERT_EQ(solution.status, SdpStatus::kOptimal) << toString(solution.status);
  EXPECT_NEAR(solution.primal_objective, optimum, 1e-8 * (1.0 + std::abs(optimum)));
  EXPECT_NEAR(solution.dual_objective, optimum, 1e-8 * (1.0 + std::abs(optimum)));
  EXPECT_LE(solution.primal_infeasibility, 1e-9);
  EXPECT_LE(solution.dual_infeasibility, 1e-9);
}

}  // namespace certreg::test
