#include "evaluation.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <limits>
#include <map>
#include <numeric>
#include <ostream>
#include <thread>
#include <tuple>

#include "certreg/local_search.hpp"
#include "certreg/quadratic_form.hpp"
#include "certreg/tools/synthetic.hpp"

namespace certreg::eval {

namespace {

// Draws of a degenerate configuration before one is kept anyway (and reported as such).
constexpr int kMaxDraws = 100;

std::mt19937_64 problemRng(std::uint64_t seed, int m_hat, int sigma_index, int trial) {
  std::seed_seq sequence{static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32),
                         static_cast<std::uint32_t>(m_hat), static_cast<std::uint32_t>(sigma_index),
                         static_cast<std::uint32_t>(trial)};
  return std::mt19937_64(sequence);
}

bool isDegenerate(Registration& reference, const std::vector<Correspondence>& correspondences) {
  const RegistrationStatus status = reference.solve(correspondences).status;
  return status == RegistrationStatus::kDegenerate || status == RegistrationStatus::kInvalidInput;
}

double quantile(std::vector<double> values, double q) {
  if (values.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(values.begin(), values.end());
  const double position = q * static_cast<double>(values.size() - 1);
  const auto below = static_cast<std::size_t>(std::floor(position));
  const std::size_t above = std::min(below + 1, values.size() - 1);
  const double fraction = position - static_cast<double>(below);
  return values[below] + fraction * (values[above] - values[below]);
}

}  // namespace

const char* toString(Method method) {
  switch (method) {
    case Method::kStrengthened:
      return "strengthened";
    case Method::kOlsson:
      return "olsson";
    case Method::kLocal:
      return "local";
    case Method::kLocalIdentity:
      return "local-identity";
  }
  return "unknown";
}

std::optional<Method> parseMethod(const std::string& name) {
  for (const Method method :
       {Method::kStrengthened, Method::kOlsson, Method::kLocal, Method::kLocalIdentity}) {
    if (name == toString(method)) return method;
  }
  return std::nullopt;
}

Problem makeSyntheticProblem(int m_hat, double sigma, int sigma_index, int trial,
                             std::uint64_t seed, Registration& reference) {
  std::mt19937_64 rng = problemRng(seed, m_hat, sigma_index, trial);
  Problem problem;
  problem.m_hat = m_hat;
  problem.sigma = sigma;
  problem.trial = trial;
  for (int draw = 0; draw < kMaxDraws; ++draw) {
    SyntheticSettings settings;
    settings.mix = randomMix(m_hat, rng);
    settings.sigma = sigma;
    problem.correspondences = generateProblem(settings, rng).correspondences;
    if (!isDegenerate(reference, problem.correspondences)) break;
    ++problem.rejected;
  }
  return problem;
}

Problem makeSubsetProblem(const std::vector<Correspondence>& all, int m_hat, int trial,
                          std::uint64_t seed, Registration& reference) {
  std::mt19937_64 rng = problemRng(seed, m_hat, 0, trial);
  Problem problem;
  problem.m_hat = m_hat;
  problem.trial = trial;
  std::vector<std::size_t> order(all.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  for (int draw = 0; draw < kMaxDraws; ++draw) {
    std::shuffle(order.begin(), order.end(), rng);
    problem.correspondences.clear();
    int count = 0;
    for (const std::size_t index : order) {
      const int added = effectiveCount(all[index]);
      if (count + added > m_hat) continue;
      problem.correspondences.push_back(all[index]);
      count += added;
      if (count == m_hat) break;
    }
    if (count != m_hat) {
      problem.correspondences.clear();
      return problem;
    }
    if (!isDegenerate(reference, problem.correspondences)) break;
    ++problem.rejected;
  }
  return problem;
}

RegistrationResult solveLocally(const std::vector<Correspondence>& correspondences, Method start) {
  RegistrationResult result;
  const auto begin = std::chrono::steady_clock::now();
  for (const Correspondence& c : correspondences) {
    if (validateCorrespondence(c) != CorrespondenceError::kNone) return result;  // kInvalidInput
  }
  const QuadraticForm form = buildQuadraticForm(correspondences);
  const MarginalForm marginal =
      marginalizeTranslation(form, RegistrationSettings{}.translation_tolerance);
  result.effective_count = form.effective_count;
  if (!marginal.translation_observable) {
    result.status = RegistrationStatus::kDegenerate;
    result.reason = "translation not observable";
    return result;
  }
  const double scale = marginal.Q.norm();
  const Matrix10d Q = scale > 0.0 ? Matrix10d(marginal.Q / scale) : marginal.Q;
  Eigen::Matrix3d R_initial = Eigen::Matrix3d::Identity();
  if (start == Method::kLocal) R_initial = linearRotation(Q).value_or(R_initial);
  result.R_target_source =
      refineRotation(Q, R_initial, RegistrationSettings{}.refinement_iterations);
  result.t_target_source = optimalTranslation(form, marginal, result.R_target_source);
  result.cost = form.cost(result.R_target_source, result.t_target_source);
  result.lower_bound = -std::numeric_limits<double>::infinity();
  result.relative_gap = std::numeric_limits<double>::infinity();
  result.status = RegistrationStatus::kNotCertified;
  result.reason = "local method: no certificate";
  result.solve_time_us =
      std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - begin).count();
  return result;
}

std::vector<Row> evaluateProblem(const std::string& experiment, const Problem& problem,
                                 const std::vector<Method>& methods, Registration& strengthened,
                                 Registration& olsson) {
  std::vector<Row> rows;
  double optimum = std::numeric_limits<double>::infinity();
  bool strengthened_run = false;
  for (const Method method : methods) {
    const auto begin = std::chrono::steady_clock::now();
    RegistrationResult result;
    if (method == Method::kStrengthened) {
      result = strengthened.solve(problem.correspondences);
      strengthened_run = true;
    } else if (method == Method::kOlsson) {
      result = olsson.solve(problem.correspondences);
    } else {
      result = solveLocally(problem.correspondences, method);
    }
    Row row;
    row.experiment = experiment;
    row.m_hat = problem.m_hat;
    row.sigma = problem.sigma;
    row.trial = problem.trial;
    row.method = method;
    row.cost = result.cost;
    row.certified = result.certified();
    row.status = result.status;
    row.time_us =
        std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - begin).count();
    if (row.certified) optimum = std::min(optimum, result.cost);
    rows.push_back(row);
  }
  if (!strengthened_run) {
    const RegistrationResult reference = strengthened.solve(problem.correspondences);
    if (reference.certified()) optimum = std::min(optimum, reference.cost);
  }
  const double floor = kOptimalityFloor * buildQuadraticForm(problem.correspondences).M.norm();
  for (Row& row : rows) {
    if (std::isfinite(optimum)) {
      row.gap = row.cost - optimum;
      row.optimal = row.gap <= kOptimalityTolerance * std::abs(optimum) + floor;
    } else {
      row.gap = std::numeric_limits<double>::quiet_NaN();
      row.optimal = false;
    }
  }
  return rows;
}

std::vector<Row> runJobs(std::size_t count, int threads,
                         const std::function<std::vector<Row>(std::size_t, int)>& job,
                         const std::function<void(std::size_t, std::size_t)>& progress) {
  std::vector<std::vector<Row>> results(count);
  std::atomic<std::size_t> next{0};
  std::atomic<std::size_t> done{0};
  std::vector<std::thread> workers;
  const int worker_count = std::max(1, threads);
  workers.reserve(static_cast<std::size_t>(worker_count));
  for (int worker = 0; worker < worker_count; ++worker) {
    workers.emplace_back([&, worker] {
      for (std::size_t index = next++; index < count; index = next++) {
        results[index] = job(index, worker);
        ++done;
      }
    });
  }
  while (done.load() < count) {
    progress(done.load(), count);
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  for (std::thread& worker : workers) worker.join();
  progress(count, count);
  std::vector<Row> rows;
  for (std::vector<Row>& result : results) {
    rows.insert(rows.end(), result.begin(), result.end());
  }
  return rows;
}

void writeCsv(std::ostream& out, const std::vector<Row>& rows) {
  out << "experiment,mhat,sigma,trial,method,cost,optimal,certified,gap,time_us,status\n";
  const auto precision = out.precision(17);
  for (const Row& row : rows) {
    out << row.experiment << ',' << row.m_hat << ',' << row.sigma << ',' << row.trial << ','
        << toString(row.method) << ',' << row.cost << ',' << (row.optimal ? 1 : 0) << ','
        << (row.certified ? 1 : 0) << ',' << row.gap << ',' << row.time_us << ','
        << certreg::toString(row.status) << '\n';
  }
  out.precision(precision);
}

void writeSummary(std::ostream& out, const std::vector<Row>& rows) {
  struct Cell {
    int problems = 0;
    int optimal = 0;
    int certified = 0;
    int unknown_optimum = 0;
    std::vector<double> times;
  };
  using Key = std::tuple<std::string, int, double, int>;
  std::map<Key, Cell> cells;
  for (const Row& row : rows) {
    Cell& cell = cells[Key{row.experiment, row.m_hat, row.sigma, static_cast<int>(row.method)}];
    ++cell.problems;
    cell.optimal += row.optimal ? 1 : 0;
    cell.certified += row.certified ? 1 : 0;
    cell.unknown_optimum += std::isnan(row.gap) ? 1 : 0;
    cell.times.push_back(row.time_us);
  }
  const auto flags = out.flags();
  const auto precision = out.precision();
  out << std::left << std::setw(12) << "experiment" << std::right << std::setw(6) << "mhat"
      << std::setw(9) << "sigma"
      << "  " << std::left << std::setw(15) << "method" << std::right << std::setw(9) << "optimal"
      << std::setw(11) << "certified" << std::setw(11) << "median_us" << std::setw(10) << "q1_us"
      << std::setw(10) << "q3_us" << std::setw(10) << "no_f*"
      << "\n";
  for (const auto& [key, cell] : cells) {
    const auto& [experiment, m_hat, sigma, method] = key;
    const double n = cell.problems;
    out << std::left << std::setw(12) << experiment << std::right << std::setw(6) << m_hat
        << std::setw(9) << std::setprecision(4) << sigma << "  " << std::left << std::setw(15)
        << toString(static_cast<Method>(method)) << std::right << std::fixed << std::setprecision(3)
        << std::setw(9) << cell.optimal / n << std::setw(11) << cell.certified / n
        << std::setprecision(1) << std::setw(11) << quantile(cell.times, 0.5) << std::setw(10)
        << quantile(cell.times, 0.25) << std::setw(10) << quantile(cell.times, 0.75)
        << std::setw(10) << cell.unknown_optimum << "\n";
    out.flags(flags);
  }
  out.precision(precision);
}

}  // namespace certreg::eval
