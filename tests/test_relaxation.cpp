#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "certreg/quadratic_form.hpp"
#include "certreg/relaxation.hpp"
#include "certreg/sdp_solver.hpp"
#include "certreg/tools/synthetic.hpp"

namespace certreg {
namespace {

// The normalised strengthened relaxation of a random problem: m_hat = 7 + i % 9, noise sigma.
SdpProblem randomRegistrationSdp(int i, double sigma, std::mt19937_64& rng) {
  SyntheticSettings settings;
  settings.mix = randomMix(7 + i % 9, rng);
  settings.sigma = sigma;
  const MarginalForm marginal = marginalizeTranslation(
      buildQuadraticForm(generateProblem(settings, rng).correspondences), 1e-10);
  return buildRelaxation(marginal.Q / marginal.Q.norm(), RelaxationType::kStrengthened);
}

// The dual matrix C - sum_k y_k A_k.
Eigen::MatrixXd dualMatrix(const SdpProblem& problem, const Eigen::VectorXd& y) {
  Eigen::MatrixXd Z = problem.C;
  for (std::size_t k = 0; k < problem.A.size(); ++k) {
    problem.A[k].addTo(Z, -y(static_cast<Eigen::Index>(k)));
  }
  return Z;
}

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
  const Eigen::MatrixXd Z = dualMatrix(problem, solution.y);
  EXPECT_GE(Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(Z).eigenvalues()(0),
            -polishShift(problem, tolerance))
      << "problem " << i;
}

Eigen::VectorXd flatten(const Eigen::MatrixXd& A) {
  return Eigen::Map<const Eigen::VectorXd>(A.data(), A.size());
}

int rank(const std::vector<Eigen::MatrixXd>& matrices) {
  Eigen::MatrixXd stacked(100, static_cast<Eigen::Index>(matrices.size()));
  for (std::size_t k = 0; k < matrices.size(); ++k)
    stacked.col(static_cast<Eigen::Index>(k)) = flatten(matrices[k]);
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(stacked);
  qr.setThreshold(1e-10);
  return static_cast<int>(qr.rank());
}

// The symmetric matrix of a quadratic function of r~ = [vec(R); y], by polarisation.
template <typename F>
Eigen::MatrixXd quadraticMatrix(F f) {
  Eigen::MatrixXd A(10, 10);
  for (int i = 0; i < 10; ++i) {
    for (int j = 0; j < 10; ++j) {
      const Eigen::VectorXd ei = Eigen::VectorXd::Unit(10, i);
      const Eigen::VectorXd ej = Eigen::VectorXd::Unit(10, j);
      A(i, j) = 0.25 * (f(ei + ej) - f(ei - ej));
    }
  }
  return A;
}

Eigen::Matrix3d rotationPart(const Eigen::VectorXd& r) {
  return Eigen::Map<const Eigen::Matrix3d>(r.data());
}

TEST(Relaxation, ConstraintsVanishOnRotations) {
  std::mt19937_64 rng(7);
  for (RelaxationType type : {RelaxationType::kStrengthened, RelaxationType::kOlsson}) {
    for (int trial = 0; trial < 50; ++trial) {
      Eigen::VectorXd r = homogeneousRotation(randomRotation(rng));
      for (const SparseSymmetricMatrix& A : rotationConstraints(type)) {
        EXPECT_NEAR(r.dot(A.toDense(10) * r), 0.0, 1e-14);
      }
    }
  }
}

TEST(Relaxation, HandednessRejectsReflections) {
  std::mt19937_64 rng(8);
  const Eigen::Matrix3d reflection = -randomRotation(rng);  // orthogonal, determinant -1
  const Eigen::VectorXd r = homogeneousRotation(reflection);
  double largest_violation = 0.0;
  for (const SparseSymmetricMatrix& A : rotationConstraints(RelaxationType::kStrengthened)) {
    largest_violation = std::max(largest_violation, std::abs(r.dot(A.toDense(10) * r)));
  }
  EXPECT_GT(largest_violation, 0.1);
  for (const SparseSymmetricMatrix& A : rotationConstraints(RelaxationType::kOlsson)) {
    EXPECT_NEAR(r.dot(A.toDense(10) * r), 0.0, 1e-14);  // O(3) only
  }
}

TEST(Relaxation, StrengthenedSetHasRank21WithTheDroppedRowConstraint) {
  // All 22 constraints of the paper, built independently from their definitions.
  std::vector<Eigen::MatrixXd> all;
  for (int j = 0; j < 3; ++j) {
    for (int k = j; k < 3; ++k) {
      all.push_back(quadraticMatrix([&](const Eigen::VectorXd& r) {
        const Eigen::Matrix3d R = rotationPart(r);
        return (R.transpose() * R)(j, k) - (j == k ? r(9) * r(9) : 0.0);
      }));
      all.push_back(quadraticMatrix([&](const Eigen::VectorXd& r) {
        const Eigen::Matrix3d R = rotationPart(r);
        return (R * R.transpose())(j, k) - (j == k ? r(9) * r(9) : 0.0);
      }));
    }
  }
  for (int i = 0; i < 3; ++i) {
    for (int l = 0; l < 3; ++l) {
      all.push_back(quadraticMatrix([&](const Eigen::VectorXd& r) {
        const Eigen::Matrix3d R = rotationPart(r);
        return (R.col(i).cross(R.col((i + 1) % 3)) - r(9) * R.col((i + 2) % 3))(l);
      }));
    }
  }
  all.emplace_back(Eigen::VectorXd::Unit(100, 99).reshaped(10, 10));  // y^2 = 1
  ASSERT_EQ(all.size(), 22u);
  EXPECT_EQ(rank(all), 21);

  const SdpProblem problem = buildRelaxation(Matrix10d::Identity(), RelaxationType::kStrengthened);
  std::vector<Eigen::MatrixXd> ours;
  for (const SparseSymmetricMatrix& A : problem.A) ours.push_back(A.toDense(10));
  EXPECT_EQ(ours.size(), 21u);
  EXPECT_EQ(rank(ours), 21);
  std::vector<Eigen::MatrixXd> together = ours;
  together.insert(together.end(), all.begin(), all.end());
  EXPECT_EQ(rank(together), 21);  // ours span exactly the paper's constraints
}

TEST(Relaxation, OlssonHasSevenIndependentConstraints) {
  const SdpProblem problem = buildRelaxation(Matrix10d::Identity(), RelaxationType::kOlsson);
  std::vector<Eigen::MatrixXd> dense;
  for (const SparseSymmetricMatrix& A : problem.A) dense.push_back(A.toDense(10));
  EXPECT_EQ(dense.size(), 7u);
  EXPECT_EQ(rank(dense), 7);
}

TEST(Relaxation, AverageRotationIsStrictlyFeasible) {
  // X = blkdiag(I9 / 3, 1) satisfies every constraint (notes sec. 2).
  Eigen::MatrixXd X = Eigen::MatrixXd::Identity(10, 10) / 3.0;
  X(9, 9) = 1.0;
  const SdpProblem problem = buildRelaxation(Matrix10d::Identity(), RelaxationType::kStrengthened);
  for (std::size_t k = 0; k < problem.A.size(); ++k) {
    EXPECT_NEAR(problem.A[k].dot(X), problem.b(static_cast<Eigen::Index>(k)), 1e-15);
  }
}

TEST(Relaxation, CarriesAStartHalfwayBetweenFeasibleAndCentred) {
  // S0 = Q - sum_k y0_k A_k = Q + tau I, tau = 0.03 ||Q||, and
  // X0 = (P^-1 / P^-1(9,9) + blkdiag(I9 / 3, 1)) / 2 with P = Q + 0.1 ||Q|| I, for both
  // relaxations: symmetric, positive definite and homogenised.
  Eigen::Matrix<double, 10, 10> G = Eigen::Matrix<double, 10, 10>::Random();
  const Matrix10d Q = G * G.transpose();
  for (RelaxationType type : {RelaxationType::kStrengthened, RelaxationType::kOlsson}) {
    const SdpProblem problem = buildRelaxation(Q, type);
    ASSERT_EQ(problem.start_X.rows(), 10);
    ASSERT_EQ(problem.start_y.size(), problem.b.size());
    const Eigen::MatrixXd S = dualMatrix(problem, problem.start_y);
    const Eigen::MatrixXd shift = S - Q;
    EXPECT_NEAR((shift - 0.03 * Q.norm() * Eigen::MatrixXd::Identity(10, 10)).norm(), 0.0,
                1e-12 * Q.norm());
    const Eigen::MatrixXd inverse =
        (Q + 0.1 * Q.norm() * Eigen::MatrixXd::Identity(10, 10)).inverse();
    Eigen::MatrixXd feasible = Eigen::MatrixXd::Identity(10, 10) / 3.0;
    feasible(9, 9) = 1.0;
    const Eigen::MatrixXd expected = 0.5 * (inverse / inverse(9, 9) + feasible);
    EXPECT_LT((problem.start_X - expected).norm(), 1e-12 * expected.norm());
    EXPECT_EQ(problem.start_X, problem.start_X.transpose());
    EXPECT_GT(problem.start_X.ldlt().vectorD().minCoeff(), 0.0);
    EXPECT_NEAR(problem.A.back().dot(problem.start_X), 1.0, 1e-15);
  }
}

TEST(Relaxation, SolverReachesTightTolerancesOnRegistrationSdps) {
  // Near the optimum X tends to rank one, the Schur complement needs a shift and the step
  // lengths shorten; the solver's default tolerance (1e-10) and 1e-11 must still be reached on
  // nearly all registration SDPs, by the interior-point iterations alone (the rank-one polish
  // off) as well as with the polish. Of these 60, without the refinement of the shifted Newton
  // step and without equal steps near the optimum, 21 stall at 1e-10 and 43 at 1e-11; with the
  // refinement alone, 0 and 21; with both, 0 and 1.
  std::mt19937_64 rng(7);
  const double sigmas[] = {0.0, 0.01, 0.1, 1.0, 10.0, 100.0, 1000.0};
  std::vector<SdpProblem> problems;
  problems.reserve(60);
  for (int i = 0; i < 60; ++i) problems.push_back(randomRegistrationSdp(i, sigmas[i % 7], rng));
  for (const bool polish : {false, true}) {
    for (SdpKernels kernels : {SdpKernels::kFastest, SdpKernels::kPortable}) {
      for (double tolerance : {SdpSettings().gap_tolerance, 1e-11}) {
        SdpSettings settings = SdpSettings::withTolerance(tolerance);
        settings.kernels = kernels;
        settings.rank_one_polish = polish;
        SdpSolver solver(settings);
        int optimal = 0;
        for (std::size_t i = 0; i < problems.size(); ++i) {
          const SdpSolution solution = solver.solve(problems[i]);
          EXPECT_TRUE(polish || !solution.polished);
          if (solution.status == SdpStatus::kOptimal) {
            ++optimal;
            continue;
          }
          EXPECT_EQ(solution.status, SdpStatus::kStalled) << "problem " << i;
          EXPECT_LE(std::max({solution.relative_gap, solution.primal_infeasibility,
                              solution.dual_infeasibility}),
                    1e-6)
              << "problem " << i;
        }
        EXPECT_GE(optimal, 57) << "tolerance " << tolerance << ", polish " << polish << ": "
                               << optimal;
      }
    }
  }
}

TEST(Relaxation, SolverAbandonsAStartThatMakesNoProgress) {
  // The relaxation's start with its multipliers replaced by ones for S0 = Q + 0.001 I (||Q|| = 1,
  // still positive definite) leaves some noisy SDPs without progress: the steps stay cut short at
  // the boundary of the cone and the solver stalls (4 of these 60). Abandoning that start for its
  // own, it reaches the optimum that it finds from its own start alone, and it abandons few
  // starts that would not have stalled.
  std::mt19937_64 rng(11);
  const double sigmas[] = {10.0, 100.0, 1000.0};
  constexpr double kTolerance = 1e-9;
  SdpSettings keep_start = SdpSettings::withTolerance(kTolerance);
  keep_start.start_stall_iterations = 0;
  SdpSolver keeping(keep_start);
  SdpSolver solver(SdpSettings::withTolerance(kTolerance));
  int stalled = 0;
  int abandoned = 0;
  for (int i = 0; i < 60; ++i) {
    SdpProblem problem = randomRegistrationSdp(i, sigmas[i % 3], rng);
    problem.start_y.setZero();
    for (const Eigen::Index diagonal_column : {0, 3, 5}) problem.start_y(diagonal_column) = -1e-3;
    problem.start_y(problem.start_y.size() - 1) = -4e-3;
    const bool kept_optimal = keeping.solve(problem).status == SdpStatus::kOptimal;
    stalled += kept_optimal ? 0 : 1;
    const SdpSolution solution = solver.solve(problem);
    ASSERT_EQ(solution.status, SdpStatus::kOptimal) << "problem " << i;
    EXPECT_TRUE(kept_optimal || solution.start_abandoned) << "problem " << i;
    abandoned += solution.start_abandoned ? 1 : 0;
    problem.start_X.resize(0, 0);
    problem.start_y.resize(0);
    const SdpSolution own = solver.solve(problem);
    EXPECT_FALSE(own.start_abandoned);
    EXPECT_NEAR(solution.primal_objective, own.primal_objective,
                4.0 * kTolerance * (1.0 + std::abs(own.primal_objective)))
        << "problem " << i;
  }
  EXPECT_GE(stalled, 3);  // 4 of these 60
  EXPECT_LE(abandoned, stalled + 2);
}

TEST(Relaxation, RankOnePolishReachesTheInteriorPointOptima) {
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
      const SdpProblem problem = randomRegistrationSdp(i, 0.01 * std::pow(10.0, i % 6), rng);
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
      EXPECT_NEAR((solution.S - dualMatrix(problem, solution.y)).norm(), tau * std::sqrt(10.0),
                  1e-12);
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

TEST(Relaxation, RankOnePolishProjectsIndefiniteMultipliersOntoPsdOnes) {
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
    problems.push_back(randomRegistrationSdp(i, 0.01 * std::pow(10.0, i % 6), rng));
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

TEST(Relaxation, RankOnePolishGoesOnToItsOwnTolerance) {
  // Solved to 1e-4 with polish_tolerance 1e-13, the polished solutions are accurate to about
  // rounding: gap and infeasibilities, and C - A^T y's smallest eigenvalue (an eigensolver's).
  std::mt19937_64 rng(17);
  SdpSettings settings = SdpSettings::withTolerance(1e-4);
  settings.polish_tolerance = 1e-13;
  SdpSolver solver(settings);
  SdpSolver plain(SdpSettings::withTolerance(1e-4));
  int polished = 0;
  for (int i = 0; i < 20; ++i) {
    const SdpProblem problem = randomRegistrationSdp(i, 0.5, rng);
    const SdpSolution solution = solver.solve(problem);
    ASSERT_EQ(solution.status, SdpStatus::kOptimal) << "problem " << i;
    if (!solution.polished) continue;
    ++polished;
    EXPECT_LE(solution.relative_gap, 1e-12) << "problem " << i;
    EXPECT_LE(solution.primal_infeasibility, 1e-12) << "problem " << i;
    const Eigen::MatrixXd Z = dualMatrix(problem, solution.y);
    EXPECT_GE(Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(Z).eigenvalues()(0), -1e-12)
        << "problem " << i;
    const SdpSolution stopped = plain.solve(problem);
    if (stopped.polished) {
      EXPECT_GT(solution.polish_steps, stopped.polish_steps) << "problem " << i;
    }
  }
  EXPECT_GE(polished, 15);
}

TEST(Relaxation, BothKernelsReachTheSameOptima) {
  // The AVX2 kernels (kFastest, on a CPU that has them) round differently from the portable
  // ones, and nothing else: on registration SDPs both reach 1e-9 with the same objective to that
  // accuracy and about as many iterations.
  std::mt19937_64 rng(11);
  SdpSettings fastest = SdpSettings::withTolerance(1e-9);
  SdpSettings portable = fastest;
  portable.kernels = SdpKernels::kPortable;
  SdpSolver fastest_solver(fastest);
  SdpSolver portable_solver(portable);
  for (int i = 0; i < 40; ++i) {
    const SdpProblem problem = randomRegistrationSdp(i, 0.1 + i % 4, rng);
    const SdpSolution a = fastest_solver.solve(problem);
    const SdpSolution b = portable_solver.solve(problem);
    ASSERT_EQ(a.status, SdpStatus::kOptimal) << "problem " << i;
    ASSERT_EQ(b.status, SdpStatus::kOptimal) << "problem " << i;
    EXPECT_NEAR(a.primal_objective, b.primal_objective, 4e-9 * (1.0 + std::abs(b.primal_objective)))
        << "problem " << i;
    EXPECT_LE(std::abs(a.iterations - b.iterations), 1) << "problem " << i;
  }
}

}  // namespace
}  // namespace certreg
