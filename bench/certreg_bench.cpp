// certreg_bench: the SDP solve beside SDPA on the same SDPs at the same accuracy, the whole
// solve for m = 10 to 10^6 correspondences, point-to-plane accumulation throughput, and the C++
// work of certreg.solve on 1000 planes.
#include <benchmark/benchmark.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>
#include <vector>

#include "certreg/certreg.hpp"
#include "certreg/tools/synthetic.hpp"

#ifdef CERTREG_HAVE_SDPA
#include <sdpa_call.h>
#endif

namespace {

using namespace certreg;

// The normalised relaxation SDPs of random problems (m_hat 7 to 15, sigma 0.1 to 1), with the
// relaxation's start (as the registration's first pass solves them) or
// without it (the solvers' default starts, as its later passes).
std::vector<SdpProblem> registrationSdps(bool with_start) {
  std::mt19937_64 rng(2017);
  std::vector<SdpProblem> problems;
  for (int i = 0; i < 32; ++i) {
    SyntheticSettings settings;
    settings.mix = randomMix(7 + i % 9, rng);
    settings.sigma = 0.1 + 0.9 * (i % 4) / 3.0;
    const QuadraticForm form = buildQuadraticForm(generateProblem(settings, rng).correspondences);
    const MarginalForm marginal = marginalizeTranslation(form, 1e-10);
    problems.push_back(
        buildRelaxation(marginal.Q / marginal.Q.norm(), RelaxationType::kStrengthened));
    if (!with_start) {
      problems.back().start_X.resize(0, 0);
      problems.back().start_y.resize(0);
    }
  }
  return problems;
}

// Args: the accuracy of both solvers (relative gap and infeasibilities) is 10^-arg0: 1e-9 as
// the certificate's gap, and 1e-6 and 1e-4 (the whole solve's first pass), where SDPA ends at
// its optimal phase; arg1 = 1 starts both from the relaxation's start.
double accuracy(const benchmark::State& state) {
  return std::pow(10.0, -static_cast<double>(state.range(0)));
}
bool withStart(const benchmark::State& state) { return state.range(1) != 0; }
void sdpArgs(benchmark::internal::Benchmark* benchmark) {
  benchmark->ArgNames({"accuracy", "start"})->Unit(benchmark::kMicrosecond);
  for (int start : {1, 0}) {
    for (int digits : {9, 6, 4}) benchmark->Args({digits, start});
  }
}

void BM_SdpSolve_certreg(benchmark::State& state) {
  const std::vector<SdpProblem> problems = registrationSdps(withStart(state));
  SdpSolver solver(SdpSettings::withTolerance(accuracy(state)));
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(solver.solve(problems[i++ % problems.size()]));
  }
  int iterations = 0;
  int polish_steps = 0;
  int polished = 0;
  for (const SdpProblem& problem : problems) {
    const SdpSolution solution = solver.solve(problem);
    iterations += solution.iterations;
    polish_steps += solution.polish_steps;
    polished += solution.polished ? 1 : 0;
  }
  const double count = static_cast<double>(problems.size());
  state.counters["mean_iterations"] = iterations / count;  // interior-point iterations
  state.counters["mean_polish_steps"] = polish_steps / count;
  state.counters["polished"] = polished;
}
BENCHMARK(BM_SdpSolve_certreg)->Apply(sdpArgs);

#ifdef CERTREG_HAVE_SDPA
// SDPA's objectives in our sign convention, whether it reached its optimal phase, and its
// iterations.
struct SdpaResult {
  double primal_objective;  // ours: <C, X>
  double dual_objective;    // ours: b^T y
  bool optimal;             // phase pdOPT
  int iterations;
};

// The same SDP through SDPA: its dual form is our primal (F0 = -C, F_k = A_k, c = b), from
// the same start as ours: SDPA's x = -y, its X = C - sum_k y_k A_k (our S), its Y our X.
SdpaResult solveWithSdpa(const SdpProblem& problem, double tolerance) {
  SDPA sdpa;
  sdpa.setParameterType(SDPA::PARAMETER_DEFAULT);
  sdpa.setParameterEpsilonStar(tolerance);
  sdpa.setParameterEpsilonDash(tolerance);
  sdpa.setDisplay(nullptr);
  // One thread: at this size SDPA's threads only add synchronisation (pinned to one core of this
  // machine 494 us a solve at 1e-9 with one, 524 with its default, 591 with two).
  sdpa.setNumThreads(1);
  const int m = static_cast<int>(problem.A.size());
  const int n = static_cast<int>(problem.C.rows());
  sdpa.inputConstraintNumber(m);
  sdpa.inputBlockNumber(1);
  sdpa.inputBlockSize(1, n);
  sdpa.inputBlockType(1, SDPA::SDP);
  sdpa.initializeUpperTriangleSpace();
  const bool has_start = problem.start_X.size() > 0;
  sdpa.setInitPoint(has_start);
  if (has_start) {
    Eigen::MatrixXd S = problem.C;
    for (int k = 0; k < m; ++k) {
      sdpa.inputInitXVec(k + 1, -problem.start_y(k));
      problem.A[static_cast<std::size_t>(k)].addTo(S, -problem.start_y(k));
    }
    for (int i = 0; i < n; ++i) {
      for (int j = i; j < n; ++j) {
        sdpa.inputInitXMat(1, i + 1, j + 1, S(i, j));
        sdpa.inputInitYMat(1, i + 1, j + 1, problem.start_X(i, j));
      }
    }
  }
  for (int k = 0; k < m; ++k) sdpa.inputCVec(k + 1, problem.b(k));
  for (int i = 0; i < n; ++i) {
    for (int j = i; j < n; ++j) {
      if (problem.C(i, j) != 0.0) sdpa.inputElement(0, 1, i + 1, j + 1, -problem.C(i, j));
    }
  }
  for (int k = 0; k < m; ++k) {
    for (const auto& e : problem.A[static_cast<std::size_t>(k)].entries) {
      sdpa.inputElement(k + 1, 1, e.row + 1, e.col + 1, e.value);
    }
  }
  sdpa.initializeUpperTriangle();
  sdpa.initializeSolve();
  sdpa.solve();
  const SdpaResult result{-sdpa.getDualObj(), -sdpa.getPrimalObj(),
                          sdpa.getPhaseValue() == SDPA::pdOPT, sdpa.getIteration()};
  sdpa.terminate();
  return result;
}

void BM_SdpSolve_SDPA(benchmark::State& state) {
  const std::vector<SdpProblem> problems = registrationSdps(withStart(state));
  const double tolerance = accuracy(state);
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(
        solveWithSdpa(problems[i++ % problems.size()], tolerance).primal_objective);
  }
  // The largest disagreement of the optima; how many SDPs SDPA ends at its optimal phase, and
  // how many of our optima lie within SDPA's final [dual, primal] objective interval.
  SdpSolver solver(SdpSettings::withTolerance(tolerance));
  double worst = 0.0;
  int sdpa_optimal = 0;
  int inside = 0;
  int iterations = 0;
  for (const SdpProblem& problem : problems) {
    const double ours = solver.solve(problem).primal_objective;
    const SdpaResult sdpa = solveWithSdpa(problem, tolerance);
    worst = std::max(worst, std::abs(ours - sdpa.primal_objective));
    sdpa_optimal += sdpa.optimal ? 1 : 0;
    iterations += sdpa.iterations;
    inside += (sdpa.dual_objective <= ours && ours <= sdpa.primal_objective) ? 1 : 0;
  }
  state.counters["max_objective_difference"] = worst;
  state.counters["sdpa_optimal_phase"] = sdpa_optimal;
  state.counters["ours_within_sdpa_interval"] = inside;
  state.counters["sdps"] = static_cast<double>(problems.size());
  state.counters["mean_iterations"] = iterations / static_cast<double>(problems.size());
}
BENCHMARK(BM_SdpSolve_SDPA)->Apply(sdpArgs);
#endif

// `count` correspondences (at least 9), a third of each kind, the points taking the remainder.
std::vector<Correspondence> mixedCorrespondences(std::int64_t count) {
  std::mt19937_64 rng(7);
  SyntheticSettings settings;
  const int each = static_cast<int>(std::max<std::int64_t>(count / 3, 3));
  settings.mix = {static_cast<int>(std::max<std::int64_t>(count - 2 * each, 3)), each, each};
  settings.sigma = 0.05;
  return generateProblem(settings, rng).correspondences;
}

void BM_Solve(benchmark::State& state) {
  const std::vector<Correspondence> correspondences = mixedCorrespondences(state.range(0));
  Registration registration;
  for (auto _ : state) benchmark::DoNotOptimize(registration.solve(correspondences));
  state.counters["correspondences"] = static_cast<double>(correspondences.size());
}
BENCHMARK(BM_Solve)->RangeMultiplier(10)->Range(10, 1000000)->Unit(benchmark::kMicrosecond);

// The paper's distribution (sec. 5.1): m_hat 7 to 21, sigma 0.01 to 1 (log-spaced), as forms.
std::vector<QuadraticForm> paperForms() {
  std::mt19937_64 rng(2026);
  std::vector<QuadraticForm> forms;
  for (int i = 0; i < 64; ++i) {
    SyntheticSettings settings;
    settings.mix = randomMix(7 + i % 15, rng);
    settings.sigma = std::pow(10.0, -2.0 + 2.0 * (i % 8) / 7.0);
    forms.push_back(buildQuadraticForm(generateProblem(settings, rng).correspondences));
  }
  return forms;
}

// Times each call of `solve` on problem i % count and reports, beside the mean, the median over
// the problems of each problem's median time (one slow outlier problem moves the mean only).
template <typename Solve>
void cycleProblems(benchmark::State& state, std::size_t count, Solve solve) {
  std::vector<std::vector<double>> times(count);
  std::size_t i = 0;
  for (auto _ : state) {
    const auto start = std::chrono::steady_clock::now();
    solve(i % count);
    times[i++ % count].push_back(
        std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start)
            .count());
  }
  std::vector<double> medians;
  for (std::vector<double>& problem_times : times) {
    if (problem_times.empty()) continue;
    std::nth_element(problem_times.begin(), problem_times.begin() + problem_times.size() / 2,
                     problem_times.end());
    medians.push_back(problem_times[problem_times.size() / 2]);
  }
  std::sort(medians.begin(), medians.end());
  state.counters["median_problem_us"] = medians[medians.size() / 2];
  state.counters["max_problem_us"] = medians.back();
}

// The whole solve from the form (marginalisation, SDP, recovery, certificate) over the paper's
// distribution; BM_PaperSdp is the SDP alone on the same problems.
void BM_PaperSolve(benchmark::State& state) {
  const std::vector<QuadraticForm> forms = paperForms();
  Registration registration;
  int certified = 0;
  for (const QuadraticForm& form : forms) certified += registration.solve(form).certified() ? 1 : 0;
  cycleProblems(state, forms.size(),
                [&](std::size_t i) { benchmark::DoNotOptimize(registration.solve(forms[i])); });
  state.counters["certified"] = certified;
}
BENCHMARK(BM_PaperSolve)->Unit(benchmark::kMicrosecond);

void BM_PaperSdp(benchmark::State& state) {
  std::vector<SdpProblem> problems;
  for (const QuadraticForm& form : paperForms()) {
    const MarginalForm marginal = marginalizeTranslation(form, 1e-10);
    problems.push_back(
        buildRelaxation(marginal.Q / marginal.Q.norm(), RelaxationType::kStrengthened));
  }
  SdpSolver solver(SdpSettings::withTolerance(accuracy(state)));
  cycleProblems(state, problems.size(),
                [&](std::size_t i) { benchmark::DoNotOptimize(solver.solve(problems[i])); });
}
// 1e-9 (the certificate's accuracy) and 1e-4 (the whole solve's first pass), from the
// relaxation's start.
BENCHMARK(BM_PaperSdp)->ArgName("accuracy")->Arg(9)->Arg(4)->Unit(benchmark::kMicrosecond);

// Random point-to-plane terms as three 3 x count arrays (unit normals).
struct PlaneTerms {
  Eigen::Matrix3Xd x, y, normals;
};

PlaneTerms planeTerms(std::int64_t count) {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> normal;
  PlaneTerms terms{Eigen::Matrix3Xd(3, count), Eigen::Matrix3Xd(3, count),
                   Eigen::Matrix3Xd(3, count)};
  for (Eigen::Index i = 0; i < count; ++i) {
    terms.x.col(i) = Eigen::Vector3d(normal(rng), normal(rng), normal(rng));
    terms.y.col(i) = Eigen::Vector3d(normal(rng), normal(rng), normal(rng));
    terms.normals.col(i) = Eigen::Vector3d(normal(rng), normal(rng), normal(rng)).normalized();
  }
  return terms;
}

// One addPointToPlane call a term.
void BM_AccumulatePointToPlane(benchmark::State& state) {
  const PlaneTerms terms = planeTerms(state.range(0));
  for (auto _ : state) {
    QuadraticFormAccumulator accumulator(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
    for (Eigen::Index i = 0; i < terms.x.cols(); ++i) {
      accumulator.addPointToPlane(terms.x.col(i), terms.y.col(i), terms.normals.col(i));
    }
    benchmark::DoNotOptimize(accumulator.form());
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) * state.range(0));
}
BENCHMARK(BM_AccumulatePointToPlane)->Arg(100000)->Arg(1000000)->Unit(benchmark::kMillisecond);

// The batch call (prefetching).
void BM_AccumulatePointToPlanes(benchmark::State& state) {
  const PlaneTerms terms = planeTerms(state.range(0));
  for (auto _ : state) {
    QuadraticFormAccumulator accumulator(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
    accumulator.addPointToPlanes(terms.x, terms.y, terms.normals);
    benchmark::DoNotOptimize(accumulator.form());
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) * state.range(0));
}
BENCHMARK(BM_AccumulatePointToPlanes)->Arg(100000)->Arg(1000000)->Unit(benchmark::kMillisecond);

// What certreg.solve(planes=(x, y, n)) does in C++ (bench/python_bench.py times the Python call
// on problems drawn alike): the centroids, the batch with weights 1 / |n|^2, the solve.
void BM_SolvePlaneBatch(benchmark::State& state) {
  const std::int64_t count = state.range(0);
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> uniform(-10.0, 10.0);
  std::normal_distribution<double> normal;
  const Eigen::Matrix3d R =
      Eigen::Quaterniond(normal(rng), normal(rng), normal(rng), normal(rng)).normalized().matrix();
  const Eigen::Vector3d t(0.5 * uniform(rng), 0.5 * uniform(rng), 0.5 * uniform(rng));
  Eigen::Matrix3Xd x(3, count), y(3, count), normals(3, count);
  for (Eigen::Index i = 0; i < count; ++i) {
    x.col(i) = Eigen::Vector3d(uniform(rng), uniform(rng), uniform(rng));
    y.col(i) = R * x.col(i) + t + 0.01 * Eigen::Vector3d(normal(rng), normal(rng), normal(rng));
    normals.col(i) = Eigen::Vector3d(normal(rng), normal(rng), normal(rng));
  }
  Registration registration;
  double solve_time_us = 0.0;
  for (auto _ : state) {
    const Eigen::VectorXd weights = normals.colwise().squaredNorm().cwiseInverse().transpose();
    QuadraticFormAccumulator accumulator(x.rowwise().mean(), y.rowwise().mean());
    accumulator.addPointToPlanes(x, y, normals, weights);
    const RegistrationResult result = registration.solve(accumulator.form());
    solve_time_us += result.solve_time_us;
    benchmark::DoNotOptimize(result);
  }
  state.counters["solve_time_us"] = solve_time_us / static_cast<double>(state.iterations());
}
BENCHMARK(BM_SolvePlaneBatch)->Arg(1000)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
