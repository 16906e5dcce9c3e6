#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <random>
#include <vector>

#include "certreg/sdp_solver.hpp"
#include "sdp_problems.hpp"
#include "test_utils.hpp"

// The rank-one polish of the SDP solver (SdpSettings::rank_one_polish).

namespace certreg {
namespace {

using test::complete;
using test::cycle;
using test::expectOptimal;
using test::maxCut;

// The shift of a polished S = C - A^T y + tau I at `tolerance` (SdpSettings::rank_one_polish).
double polishShift(const SdpProblem& problem, double tolerance) {
  return tolerance * (1.0 + problem.C.norm()) / (2.0 * std::sqrt(10.0));
}

// A polished solution is a rank-one X with C - A^T y PSD to the shift, by an eigensolver
// (independently of the Cholesky test the solver makes).
void expectRankOneWithPsdDual(const SdpProblem& problem, const SdpSolution& solution,
                              double tolerance, std::size_t i) {
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> X(solution.X);
  EXPECT_LE(std::abs(X.eigenvalues()(8)), 1e-12 * X.eigenvalues()(9)) << "problem " << i;
  const Eigen::MatrixXd Z = test::dualMatrix(problem, solution.y);
  EXPECT_GE(Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(Z).eigenvalues()(0),
            -polishShift(problem, tolerance))
      << "problem " << i;
}

TEST(RankOnePolish, MaxCutOfAnEvenCycleIsPolishedToItsRankOneSolution) {
  // C6 is bipartite: the relaxation is tight, its one solution X = x x^T with x alternating in
  // sign (every edge cut, 6). G = W W^T is diagonal there: no tangent directions.
  const SdpProblem problem = maxCut(6, cycle(6));
  expectOptimal(problem, -6.0);
  const SdpSolution solution = SdpSolver().solve(problem);
  EXPECT_TRUE(solution.polished);
  EXPECT_GT(solution.polish_steps, 0);
  for (int i = 0; i < 6; ++i) {
    for (int j = 0; j < 6; ++j) {
      EXPECT_NEAR(solution.X(i, j), (i + j) % 2 == 0 ? 1.0 : -1.0, 1e-9) << i << ", " << j;
    }
  }
  SdpSettings interior_point_only;
  interior_point_only.rank_one_polish = false;
  const SdpSolution unpolished = SdpSolver(interior_point_only).solve(problem);
  ASSERT_EQ(unpolished.status, SdpStatus::kOptimal);
  EXPECT_FALSE(unpolished.polished);
  EXPECT_EQ(unpolished.polish_steps, 0);
  EXPECT_GT(unpolished.iterations, solution.iterations);
}

TEST(RankOnePolish, RejectsAStationaryPointThatIsNotOptimal) {
  // Max-cut of the triangle: the relaxation's optimum 9/4 has rank two; the cut x = (1, -1, 1)
  // (2 edges) is a rank-one point where A(x x^T) = b and (C - A^T y) x = 0 for some y, with
  // C - A^T y indefinite. Started next to it (the polish is tried from the first iteration on),
  // Newton's method converges there, and the PSD test must turn that point down.
  SdpProblem problem = maxCut(3, complete(3));
  const Eigen::Vector3d cut(1.0, -1.0, 1.0);
  problem.start_X = cut * cut.transpose() + 0.01 * Eigen::Matrix3d::Identity();
  problem.start_y = -3.0 * Eigen::VectorXd::Ones(3);  // S = C + 3 I > 0
  const SdpSolution solution = SdpSolver().solve(problem);
  ASSERT_EQ(solution.status, SdpStatus::kOptimal);
  EXPECT_NEAR(solution.primal_objective, -9.0 / 4.0, 1e-8);
  EXPECT_FALSE(solution.polished);
  EXPECT_GT(solution.polish_steps, 0);
}

TEST(RankOnePolish, ReachesTheInteriorPointOptima) {
  // On tight registration SDPs the polish takes over within a few interior-point iterations: its
  // optimum is the one the interior-point method alone reaches at 1e-10, its X has rank one,
  // and its S = C - A^T y + tau I and C - A^T y itself are PSD to the tolerance (checked here
  // by an eigensolver, independently of the Cholesky test the solver makes).
  std::mt19937_64 rng(13);
  SdpSettings reference_settings;  // 1e-10
  reference_settings.rank_one_polish = false;
  SdpSolver reference_solver(reference_settings);
  for (const double tolerance : {1e-4, 1e-9}) {
    SdpSolver solver(SdpSettings::withTolerance(tolerance));
    int polished = 0;
    int polished_by_the_second_iteration = 0;
    int iterations = 0;
    int reference_iterations = 0;
    for (int i = 0; i < 40; ++i) {
      const SdpProblem problem = test::randomRegistrationSdp(i, 0.01 * std::pow(10.0, i % 6), rng);
      const SdpSolution reference = reference_solver.solve(problem);
      const SdpSolution solution = solver.solve(problem);
      ASSERT_EQ(reference.status, SdpStatus::kOptimal) << "problem " << i;
      ASSERT_EQ(solution.status, SdpStatus::kOptimal) << "problem " << i;
      EXPECT_NEAR(solution.primal_objective, reference.primal_objective,
                  (2.0 * tolerance + 1e-10) * (1.0 + std::abs(reference.primal_objective)))
          << "problem " << i;
      EXPECT_LE(solution.relative_gap, tolerance);
      EXPECT_LE(solution.primal_infeasibility, tolerance);
      EXPECT_LE(solution.dual_infeasibility, tolerance);
      iterations += solution.iterations;
      reference_iterations += reference.iterations;
      if (!solution.polished) continue;
      ++polished;
      if (solution.iterations <= 2) ++polished_by_the_second_iteration;
      EXPECT_GT(solution.polish_steps, 0);
      expectRankOneWithPsdDual(problem, solution, tolerance, static_cast<std::size_t>(i));
      const double tau = polishShift(problem, tolerance);
      EXPECT_NEAR((solution.S - test::dualMatrix(problem, solution.y)).norm(),
                  tau * std::sqrt(10.0), 1e-12);
      EXPECT_GE(Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(solution.S).eigenvalues()(0), 0.0)
          << "problem " << i;
    }
    EXPECT_GE(polished, tolerance < 1e-6 ? 36 : 30) << "tolerance " << tolerance;
    EXPECT_LT(iterations, reference_iterations / 2) << "tolerance " << tolerance;
    // Started from the predictor's full step, the polish takes over within the second
    // iteration on 23 and 20 of these 40 at 1e-4 and 1e-9 (from X itself, on 19 and 17).
    EXPECT_GE(polished_by_the_second_iteration, tolerance < 1e-6 ? 19 : 21)
        << "tolerance " << tolerance;
  }
}

TEST(RankOnePolish, ProjectsIndefiniteMultipliersOntoPsdOnes) {
  // At a rank-one point of the strengthened relaxation the multipliers are not unique, and
  // Newton's least-norm steps can end at a y with C - A^T y indefinite although the point is
  // optimal. Then the polish projects the interior-point iterate's y onto the point's
  // multipliers: on these problems it does so 10 times at each tolerance (without it those
  // problems are left to more interior-point iterations), and every such solution is optimal,
  // checked independently: the reference objective, X of rank one, and C - A^T y PSD to tau by
  // an eigensolver.
  std::mt19937_64 rng(13);
  SdpSettings reference_settings;  // 1e-10
  reference_settings.rank_one_polish = false;
  SdpSolver reference_solver(reference_settings);
  std::vector<SdpProblem> problems;
  problems.reserve(40);
  for (int i = 0; i < 40; ++i) {
    problems.push_back(test::randomRegistrationSdp(i, 0.01 * std::pow(10.0, i % 6), rng));
  }
  for (const double tolerance : {1e-4, 1e-9}) {
    SdpSolver solver(SdpSettings::withTolerance(tolerance));
    int projected = 0;
    for (std::size_t i = 0; i < problems.size(); ++i) {
      const SdpSolution solution = solver.solve(problems[i]);
      ASSERT_EQ(solution.status, SdpStatus::kOptimal) << "problem " << i;
      if (!solution.multipliers_projected) continue;
      ++projected;
      EXPECT_TRUE(solution.polished);
      const SdpSolution reference = reference_solver.solve(problems[i]);
      EXPECT_NEAR(solution.primal_objective, reference.primal_objective,
                  (2.0 * tolerance + 1e-10) * (1.0 + std::abs(reference.primal_objective)))
          << "problem " << i;
      EXPECT_LE(solution.relative_gap, tolerance);
      expectRankOneWithPsdDual(problems[i], solution, tolerance, i);
    }
    EXPECT_GE(projected, 2) << "tolerance " << tolerance;
  }
}

TEST(RankOnePolish, GoesOnToItsOwnTolerance) {
  // Solved to 1e-4 with polish_tolerance 1e-13, the polished solutions are accurate to about
  // rounding: gap and infeasibilities, and C - A^T y's smallest eigenvalue (an eigensolver's).
  std::mt19937_64 rng(17);
  SdpSettings settings = SdpSettings::withTolerance(1e-4);
  settings.polish_tolerance = 1e-13;
  SdpSolver solver(settings);
  SdpSolver plain(SdpSettings::withTolerance(1e-4));
  int polished = 0;
  for (int i = 0; i < 20; ++i) {
    const SdpProblem problem = test::randomRegistrationSdp(i, 0.5, rng);
    const SdpSolution solution = solver.solve(problem);
    ASSERT_EQ(solution.status, SdpStatus::kOptimal) << "problem " << i;
    if (!solution.polished) continue;
    ++polished;
    EXPECT_LE(solution.relative_gap, 1e-12) << "problem " << i;
    EXPECT_LE(solution.primal_infeasibility, 1e-12) << "problem " << i;
    const Eigen::MatrixXd Z = test::dualMatrix(problem, solution.y);
    EXPECT_GE(Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(Z).eigenvalues()(0), -1e-12)
        << "problem " << i;
    const SdpSolution stopped = plain.solve(problem);
    if (stopped.polished) {
      EXPECT_GT(solution.polish_steps, stopped.polish_steps) << "problem " << i;
    }
  }
  EXPECT_GE(polished, 15);
}

}  // namespace
}  // namespace certreg
