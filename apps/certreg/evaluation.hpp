#pragma once

#include <cstdint>
#include <functional>
#include <iosfwd>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "certreg/correspondence.hpp"
#include "certreg/registration.hpp"

namespace certreg::eval {

/// The methods `certreg eval` compares (paper sec. 5): our strengthened relaxation, the Olsson
/// relaxation baseline, and a local method (Newton on SO(3), no certificate) started from the
/// linear solution projected onto SO(3) or from the identity.
enum class Method { kStrengthened, kOlsson, kLocal, kLocalIdentity };

const char* toString(Method method);
std::optional<Method> parseMethod(const std::string& name);

/// One problem of an experiment cell.
struct Problem {
  std::vector<Correspondence> correspondences;
  int m_hat = 0;
  double sigma = 0.0;
  int trial = 0;
  int rejected = 0;  // degenerate draws discarded before this one
};

/// One CSV row: a problem solved by one method. f* is the lowest certified cost of the problem
/// over the methods run and the reference solve; without any certificate it is unknown (NaN),
/// and then `optimal` is false and `gap` NaN.
struct Row {
  std::string experiment;
  int m_hat = 0;
  double sigma = 0.0;
  int trial = 0;
  Method method = Method::kStrengthened;
  double cost = 0.0;
  bool optimal = false;    // cost within 1e-6 relative of f* (or of rounding when f* is ~0)
  bool certified = false;  // the method's own certificate
  double gap = 0.0;        // cost - f*
  double time_us = 0.0;    // the whole method, from correspondences to pose
  RegistrationStatus status = RegistrationStatus::kNotCertified;
};

/// `optimal`: cost - f* <= kOptimalityTolerance * f* + kOptimalityFloor * ||M||_F, the floor
/// covering noise-free problems, where f* is rounding error.
inline constexpr double kOptimalityTolerance = 1e-6;
inline constexpr double kOptimalityFloor = 1e-12;

/// The paper's synthetic problem (sec. 5.1, supplementary sec. 6.1): a random mix of points,
/// lines and planes adding up to m_hat, primitives in a ball of radius 10, noise sigma.
/// Degenerate draws (the reference solve reports `degenerate`) are discarded and redrawn, as
/// the paper does. Deterministic in (seed, m_hat, sigma_index, trial).
Problem makeSyntheticProblem(int m_hat, double sigma, int sigma_index, int trial,
                             std::uint64_t seed, Registration& reference);

/// A random subset of `all` with effective count exactly m_hat (paper sec. 5.2), degenerate
/// subsets redrawn. Empty correspondences when no subset of that m_hat exists.
Problem makeSubsetProblem(const std::vector<Correspondence>& all, int m_hat, int trial,
                          std::uint64_t seed, Registration& reference);

/// The local method: Newton on SO(3) on the marginalised cost, started as a practitioner would,
/// from the linear solution projected onto SO(3) (kLocal) or from the identity
/// (kLocalIdentity). Never certified: its status is `not_certified` (or why it could not run).
RegistrationResult solveLocally(const std::vector<Correspondence>& correspondences, Method start);

/// Solves one problem with every method and fills the rows (same order as `methods`).
/// `strengthened` and `olsson` are the two relaxations; the strengthened one also serves as
/// the reference for f* when it is not among the methods.
std::vector<Row> evaluateProblem(const std::string& experiment, const Problem& problem,
                                 const std::vector<Method>& methods, Registration& strengthened,
                                 Registration& olsson);

/// Runs `count` jobs on `threads` workers; `job(index, worker)` returns the rows of job `index`.
/// Rows come back in job order, whatever the thread count. `progress(done, count)` is called
/// from the calling thread while the workers run.
std::vector<Row> runJobs(std::size_t count, int threads,
                         const std::function<std::vector<Row>(std::size_t, int)>& job,
                         const std::function<void(std::size_t, std::size_t)>& progress);

/// CSV contract: header `experiment,mhat,sigma,trial,method,cost,optimal,certified,gap,time_us,
/// status`, booleans as 0/1, doubles with 17 significant digits.
void writeCsv(std::ostream& out, const std::vector<Row>& rows);

/// Per (experiment, m_hat, sigma, method): optimality and certification ratios, and the
/// median and quartiles of the time, as an aligned table.
void writeSummary(std::ostream& out, const std::vector<Row>& rows);

}  // namespace certreg::eval
