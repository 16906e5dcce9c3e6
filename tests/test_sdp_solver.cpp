#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <initializer_list>
#include <limits>
#include <sstream>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "certreg/sdp_solver.hpp"
#include "sdp_kernels.hpp"
#include "sdp_problems.hpp"
#include "test_utils.hpp"

namespace certreg {
namespace {

using test::complete;
using test::cycle;
using test::expectOptimal;
using test::lovaszTheta;
using test::maxCut;
using test::single;

TEST(SdpSolver, LovaszThetaOfTheFiveCycleIsSqrtFive) {
  expectOptimal(lovaszTheta(5, cycle(5)), -std::sqrt(5.0));
}

// theta(C_n) = n cos(pi / n) / (1 + cos(pi / n)) for odd n (Lovasz, 1979). One solver from the
// smallest to the largest and back: its tables of the constraints are rebuilt at each size.
TEST(SdpSolver, LovaszThetaOfLargerOddCyclesHasItsClosedForm) {
  SdpSolver solver;
  for (const int n : {9, 25, 41, 9}) {
    const double c = std::cos(std::acos(-1.0) / n);
    const SdpSolution solution = solver.solve(lovaszTheta(n, cycle(n)));
    ASSERT_EQ(solution.status, SdpStatus::kOptimal) << "n = " << n;
    EXPECT_NEAR(solution.primal_objective, -n * c / (1.0 + c), 1e-8) << "n = " << n;
  }
}

TEST(SdpSolver, LovaszThetaOfTheCompleteGraphIsOne) {
  expectOptimal(lovaszTheta(6, complete(6)), -1.0);
}

TEST(SdpSolver, MaxCutOfTheFiveCycle) {
  // Goemans-Williamson bound of C5: (25 + 5 sqrt 5) / 8, at an X of rank two: not polished.
  expectOptimal(maxCut(5, cycle(5)), -(25.0 + 5.0 * std::sqrt(5.0)) / 8.0);
  EXPECT_FALSE(SdpSolver().solve(maxCut(5, cycle(5))).polished);
}

TEST(SdpSolver, MaxCutOfCompleteGraphs) {
  for (int n : {3, 4, 7}) expectOptimal(maxCut(n, complete(n)), -n * n / 4.0);  // n^2 / 4
}

// Reads one SDPA sparse file with a single block: C stored as minus our C (CSDP maximises).
SdpProblem readSdpa(const std::string& path) {
  std::ifstream file(path);
  int m = 0;
  int blocks = 0;
  int n = 0;
  file >> m >> blocks >> n;
  SdpProblem problem;
  problem.b.resize(m);
  for (int k = 0; k < m; ++k) file >> problem.b(k);
  problem.C = Eigen::MatrixXd::Zero(n, n);
  problem.A.resize(static_cast<std::size_t>(m));
  int k = 0;
  int block = 0;
  int i = 0;
  int j = 0;
  double value = 0.0;
  while (file >> k >> block >> i >> j >> value) {
    if (k == 0) {
      problem.C(i - 1, j - 1) = -value;
      problem.C(j - 1, i - 1) = -value;
    } else {
      problem.A[static_cast<std::size_t>(k - 1)].entries.push_back({i - 1, j - 1, value});
    }
  }
  return problem;
}

// With each kernel: the 10 x 10 one (random_sdp_3) runs the AVX2 kernels where the CPU has them.
class SdpSolverWithKernels : public ::testing::TestWithParam<SdpKernels> {};

TEST_P(SdpSolverWithKernels, RandomSdpsMatchGoldenValuesFromCsdp) {
  std::ifstream index(std::string(CERTREG_TEST_DATA_DIR) + "/random_sdps.txt");
  ASSERT_TRUE(index) << "missing tests/data/random_sdps.txt";
  int checked = 0;
  for (std::string line; std::getline(index, line);) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    std::string file;
    int n = 0;
    int m = 0;
    double primal = 0.0;
    double dual = 0.0;
    fields >> file >> n >> m >> primal >> dual;
    SCOPED_TRACE(file);
    const SdpProblem problem = readSdpa(std::string(CERTREG_TEST_DATA_DIR) + "/" + file);
    ASSERT_EQ(problem.C.rows(), n);
    ASSERT_EQ(static_cast<int>(problem.A.size()), m);
    expectOptimal(problem, 0.5 * (primal + dual), GetParam());
    ++checked;
  }
  EXPECT_EQ(checked, 5);
}

TEST(SdpSolver, DetectsPrimalInfeasibility) {
  // X PSD with X_00 = -1.
  SdpProblem problem;
  problem.C = Eigen::MatrixXd::Identity(3, 3);
  problem.A.push_back(single(0, 0, 1.0));
  problem.b = Eigen::VectorXd::Constant(1, -1.0);
  EXPECT_EQ(SdpSolver().solve(problem).status, SdpStatus::kPrimalInfeasible);
}

TEST(SdpSolver, DetectsDualInfeasibility) {
  // min -X_00 s.t. X_11 = 1: unbounded below.
  SdpProblem problem;
  problem.C = Eigen::MatrixXd::Zero(2, 2);
  problem.C(0, 0) = -1.0;
  problem.A.push_back(single(1, 1, 1.0));
  problem.b = Eigen::VectorXd::Ones(1);
  EXPECT_EQ(SdpSolver().solve(problem).status, SdpStatus::kDualInfeasible);
}

// Each malformed problem gets kInvalidProblem and nothing else: no iterate is read or written
// (under AddressSanitizer a read outside C would fail the test), and the same solver then solves
// a well-formed problem as a fresh one does.
TEST(SdpSolver, RejectsMalformedProblems) {
  const SdpProblem valid = lovaszTheta(5, cycle(5));
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<std::pair<std::string, SdpProblem>> malformed;
  auto add = [&](const std::string& name, auto change) {
    SdpProblem problem = valid;
    change(problem);
    malformed.emplace_back(name, problem);
  };
  add("empty C", [](SdpProblem& p) { p.C.resize(0, 0); });
  add("C not square", [](SdpProblem& p) { p.C.conservativeResize(5, 4); });
  add("C not finite", [&](SdpProblem& p) { p.C(1, 2) = nan; });
  add("b shorter than A", [](SdpProblem& p) { p.b.conservativeResize(p.b.size() - 1); });
  add("b not finite", [](SdpProblem& p) { p.b(0) = std::numeric_limits<double>::infinity(); });
  add("row outside C", [](SdpProblem& p) { p.A[1].entries[0].row = 5; });
  add("column outside C", [](SdpProblem& p) { p.A[2].entries[0].col = 7; });
  add("negative index", [](SdpProblem& p) { p.A[0].entries[3].row = -1; });
  add("value not finite", [&](SdpProblem& p) { p.A[3].entries[0].value = nan; });
  SdpSolver solver;
  for (const auto& [name, problem] : malformed) {
    const SdpSolution solution = solver.solve(problem);
    EXPECT_EQ(solution.status, SdpStatus::kInvalidProblem) << name;
    EXPECT_STREQ(toString(solution.status), "invalid_problem") << name;
    EXPECT_EQ(solution.X.size(), 0) << name;
    EXPECT_EQ(solution.iterations, 0) << name;
  }
  const SdpSolution expected = SdpSolver().solve(valid);
  const SdpSolution solution = solver.solve(valid);
  ASSERT_EQ(solution.status, SdpStatus::kOptimal);
  EXPECT_EQ(solution.primal_objective, expected.primal_objective);
}

TEST(SdpSolver, ReportsTheIterationLimit) {
  SdpSettings settings;
  settings.max_iterations = 2;
  const SdpSolution solution = SdpSolver(settings).solve(lovaszTheta(5, cycle(5)));
  EXPECT_EQ(solution.status, SdpStatus::kIterationLimit);
  EXPECT_EQ(solution.iterations, 2);
}

TEST(SdpSolver, ReportsAStallWhenTheToleranceIsUnreachable) {
  SdpSettings settings;
  settings.gap_tolerance = 1e-30;
  settings.feasibility_tolerance = 1e-30;
  const SdpSolution solution = SdpSolver(settings).solve(lovaszTheta(5, cycle(5)));
  EXPECT_EQ(solution.status, SdpStatus::kStalled);
  EXPECT_NEAR(solution.primal_objective, -std::sqrt(5.0), 1e-8);  // the best iterate is kept
}

TEST(SdpSolver, ReusedSolverGivesIdenticalAnswers) {
  SdpSolver solver;
  const SdpSolution first = solver.solve(maxCut(5, cycle(5)));
  solver.solve(lovaszTheta(6, complete(6)));
  const SdpSolution again = solver.solve(maxCut(5, cycle(5)));
  EXPECT_EQ(first.primal_objective, again.primal_objective);
  EXPECT_EQ(first.iterations, again.iterations);
}

// The solver keeps its tables of the constraints while they stay the same; constraints that
// change alone (the same sizes and counts of terms, other positions or signs) must be seen.
TEST(SdpSolver, ReusedSolverSeesChangedConstraintsOfTheSameShape) {
  const SdpProblem cycle_theta = lovaszTheta(5, cycle(5));
  // A triangle with a path from it: a perfect graph with independence number 2, so theta is 2.
  const SdpProblem other_theta = lovaszTheta(5, {{0, 1}, {1, 2}, {2, 3}, {3, 4}, {0, 2}});
  SdpProblem negated = other_theta;
  negated.A[1].entries[0].value = -1.0;  // -X_01 = 0: the same feasible set
  SdpSolver reused;
  for (const SdpProblem* problem : std::initializer_list<const SdpProblem*>{
           &cycle_theta, &other_theta, &negated, &cycle_theta}) {
    const SdpSolution expected = SdpSolver().solve(*problem);
    const SdpSolution solution = reused.solve(*problem);
    ASSERT_EQ(solution.status, SdpStatus::kOptimal);
    EXPECT_EQ(solution.primal_objective, expected.primal_objective);
    EXPECT_EQ(solution.iterations, expected.iterations);
  }
  EXPECT_NEAR(reused.solve(other_theta).primal_objective, -2.0, 1e-8);
  EXPECT_NEAR(reused.solve(negated).primal_objective, -2.0, 1e-8);
  EXPECT_NEAR(reused.solve(cycle_theta).primal_objective, -std::sqrt(5.0), 1e-8);
}

TEST(SdpSolver, StartsFromAValidStartAndIgnoresAnInvalidOne) {
  // Lovasz theta of the 5-cycle: X = I / 5 is strictly feasible, and y = (-1, 0, ...) gives
  // S = -J + I, which is not PSD; y = (-6, 0, ...) gives S = 6 I - J > 0.
  SdpProblem problem = lovaszTheta(5, cycle(5));
  SdpSettings no_iterations;
  no_iterations.max_iterations = 0;
  SdpSolver solver(no_iterations);
  const SdpSolution default_start = solver.solve(problem);

  problem.start_X = Eigen::MatrixXd::Identity(5, 5) / 5.0;
  problem.start_y = Eigen::VectorXd::Zero(6);
  problem.start_y(0) = -6.0;
  const SdpSolution started = solver.solve(problem);
  EXPECT_EQ(started.X, problem.start_X);
  EXPECT_EQ(started.y, problem.start_y);
  EXPECT_EQ(started.primal_infeasibility, 0.0);  // a feasible start stays feasible
  const SdpSolution solved = SdpSolver().solve(problem);
  EXPECT_EQ(solved.status, SdpStatus::kOptimal);
  EXPECT_NEAR(solved.primal_objective, -std::sqrt(5.0), 1e-8);

  problem.start_y(0) = -1.0;  // S not positive definite
  EXPECT_EQ(solver.solve(problem).X, default_start.X);
  problem.start_y(0) = -6.0;
  problem.start_X(0, 0) = -1.0;  // X not positive definite
  EXPECT_EQ(solver.solve(problem).X, default_start.X);
  problem.start_X = Eigen::MatrixXd::Identity(5, 5) / 5.0;
  problem.start_X(0, 1) = 0.05;  // not symmetric (its lower triangle alone is a valid start)
  EXPECT_EQ(solver.solve(problem).X, default_start.X);
  problem.start_X = Eigen::MatrixXd::Identity(4, 4);  // wrong size
  EXPECT_EQ(solver.solve(problem).X, default_start.X);
}

// On registration SDPs (strengthened relaxations of random problems), with each kernel and with
// the rank-one polish on and off.
class SdpSolverWithKernelsAndPolish
    : public ::testing::TestWithParam<std::tuple<SdpKernels, bool>> {};

TEST_P(SdpSolverWithKernelsAndPolish, ReachesTightTolerancesOnRegistrationSdps) {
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
  for (int i = 0; i < 60; ++i)
    problems.push_back(test::randomRegistrationSdp(i, sigmas[i % 7], rng));
  const auto [kernels, polish] = GetParam();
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
    EXPECT_GE(optimal, 57) << "tolerance " << tolerance << ", polish " << polish << ": " << optimal;
  }
}

TEST(SdpSolver, AbandonsAStartThatMakesNoProgress) {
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
    SdpProblem problem = test::randomRegistrationSdp(i, sigmas[i % 3], rng);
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

TEST(SdpSolver, BothKernelsReachTheSameOptimaOnRegistrationSdps) {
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
    const SdpProblem problem = test::randomRegistrationSdp(i, 0.1 + i % 4, rng);
    const SdpSolution a = fastest_solver.solve(problem);
    const SdpSolution b = portable_solver.solve(problem);
    ASSERT_EQ(a.status, SdpStatus::kOptimal) << "problem " << i;
    ASSERT_EQ(b.status, SdpStatus::kOptimal) << "problem " << i;
    EXPECT_NEAR(a.primal_objective, b.primal_objective, 4e-9 * (1.0 + std::abs(b.primal_objective)))
        << "problem " << i;
    EXPECT_LE(std::abs(a.iterations - b.iterations), 1) << "problem " << i;
  }
}

INSTANTIATE_TEST_SUITE_P(Kernels, SdpSolverWithKernels,
                         ::testing::Values(SdpKernels::kFastest, SdpKernels::kPortable));
INSTANTIATE_TEST_SUITE_P(KernelsAndPolish, SdpSolverWithKernelsAndPolish,
                         ::testing::Combine(::testing::Values(SdpKernels::kFastest,
                                                              SdpKernels::kPortable),
                                            ::testing::Bool()));

#if CERTREG_HAVE_AVX2_KERNELS
// The step lengths' tridiagonal reduction of two matrices at once: each lane's T has the
// eigenvalues of its matrix (an orthogonal similarity), checked against Eigen's solver.
TEST(SdpKernels, PairedTridiagonalisationKeepsBothSpectra) {
  if (!sdp_kernels::haveAvx2()) GTEST_SKIP() << "this CPU lacks AVX2 or FMA";
  std::srand(7);
  for (int n : {10, 7, 3}) {
    const Eigen::MatrixXd first = Eigen::MatrixXd::Random(n, n);
    const Eigen::MatrixXd second = Eigen::MatrixXd::Random(n, n);
    // The second with a zero column below its first entry: no reflection at k = 0 there.
    Eigen::MatrixXd with_zero_column = second + second.transpose();
    with_zero_column.col(0).tail(n - 1).setZero();
    with_zero_column.row(0).tail(n - 1).setZero();
    const Eigen::MatrixXd matrices[2] = {first + first.transpose(), with_zero_column};
    const auto size = static_cast<std::size_t>(n);
    std::vector<sdp_kernels::Pair> a(size * size);
    for (int j = 0; j < n; ++j) {
      for (int i = j; i < n; ++i) {
        const std::size_t offset = static_cast<std::size_t>(j) * size + static_cast<std::size_t>(i);
        for (int p = 0; p < 2; ++p) a[offset][p] = matrices[p](i, j);
      }
    }
    std::vector<sdp_kernels::Pair> v(size), w(v), diagonal(v), off_diagonal(v);
    sdp_kernels::tridiagonalizePairsAvx2(a.data(), v.data(), w.data(), n, diagonal.data(),
                                         off_diagonal.data());
    for (int p = 0; p < 2; ++p) {
      Eigen::MatrixXd T = Eigen::MatrixXd::Zero(n, n);
      for (int i = 0; i < n; ++i) T(i, i) = diagonal[static_cast<std::size_t>(i)][p];
      for (int i = 0; i + 1 < n; ++i) {
        T(i + 1, i) = T(i, i + 1) = off_diagonal[static_cast<std::size_t>(i)][p];
      }
      const Eigen::VectorXd expected =
          Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(matrices[p]).eigenvalues();
      const Eigen::VectorXd reduced =
          Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(T).eigenvalues();
      EXPECT_LT((reduced - expected).cwiseAbs().maxCoeff(), 1e-12 * matrices[p].norm())
          << "n " << n << ", lane " << p;
    }
  }
}
#endif

}  // namespace
}  // namespace certreg
