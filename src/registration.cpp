#include "certreg/registration.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/QR>
#include <chrono>
#include <cmath>
#include <limits>

#include "certificate.hpp"
#include "certreg/local_search.hpp"
#include "certreg/so3.hpp"
#include "dual_bound.hpp"
#include "form_internals.hpp"
#include "recovery.hpp"

namespace certreg {

const char* toString(RegistrationStatus status) {
  switch (status) {
    case RegistrationStatus::kCertified:
      return "certified";
    case RegistrationStatus::kNotCertified:
      return "not_certified";
    case RegistrationStatus::kDegenerate:
      return "degenerate";
    case RegistrationStatus::kInvalidInput:
      return "invalid_input";
    case RegistrationStatus::kSolverFailed:
      return "solver_failed";
  }
  return "unknown";
}

const char* toString(CertifiedBy certified_by) {
  switch (certified_by) {
    case CertifiedBy::kNone:
      return "none";
    case CertifiedBy::kRelativeGap:
      return "relative";
    case CertifiedBy::kAbsoluteFloor:
      return "absolute_floor";
  }
  return "unknown";
}

Eigen::Matrix4d RegistrationResult::T_target_source() const {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = R_target_source;
  T.topRightCorner<3, 1>() = t_target_source;
  return T;
}

std::string RegistrationResult::message() const {
  if (offending_index) return "correspondence " + std::to_string(*offending_index) + ": " + reason;
  return reason;
}

namespace {

// A result for `form`, its status and reason still to be set.
RegistrationResult resultFor(const QuadraticForm& form, RelaxationType relaxation) {
  RegistrationResult result;
  result.relaxation = relaxation;
  result.effective_count = form.effective_count;
  return result;
}

void setStatus(RegistrationResult& result, RegistrationStatus status, std::string reason) {
  result.status = status;
  result.reason = std::move(reason);
}

constexpr int kMinimumEffectiveCount = 7;     // paper sec. 5, after Ramalingam and Taguchi
constexpr double kNearNullEigenvalue = 1e-8;  // of the normalised Z, for polishing
// A near-null direction is kept for polishing when this much of it is orthogonal to r~.
constexpr double kNearNullOrthogonal = 0.5;
// The uniqueness search: once around the pose, once more if it found a cheaper rotation.
constexpr int kUniquenessSearches = 2;

}  // namespace

Registration::Registration(RegistrationSettings settings)
    : settings_(settings), sdp_solver_(settings.sdp) {}

RegistrationResult solve(const std::vector<Correspondence>& correspondences,
                         const RegistrationSettings& settings) {
  return Registration(settings).solve(correspondences);
}

RegistrationResult Registration::solve(const std::vector<Correspondence>& correspondences) {
  RegistrationResult result;
  result.relaxation = settings_.relaxation;
  result.status = RegistrationStatus::kInvalidInput;
  if (correspondences.empty()) {
    result.reason = "no correspondences";
    return result;
  }
  // Validation and the centroids in one pass over the data.
  CentroidSum centroids(correspondences.size());
  for (std::size_t i = 0; i < correspondences.size(); ++i) {
    const Correspondence& c = correspondences[i];
    if (const CorrespondenceError error = validateCorrespondence(c);
        error != CorrespondenceError::kNone) {
      result.offending_index = i;
      result.reason = toString(error);
      return result;
    }
    centroids.add(c);
  }
  QuadraticFormAccumulator accumulator(centroids.source, centroids.target);
  for (const Correspondence& c : correspondences) accumulator.add(c);
  return solve(accumulator.form());
}

RegistrationResult Registration::solve(const QuadraticForm& form) {
  RegistrationResult invalid = resultFor(form, settings_.relaxation);
  if (form.effective_count < kMinimumEffectiveCount) {
    std::string sum = "m_hat = 3 x " + std::to_string(form.point_count) + " points + 2 x " +
                      std::to_string(form.line_count) + " lines + " +
                      std::to_string(form.plane_count) + " planes";
    if (form.information_rank > 0) {
      sum += " + " + std::to_string(form.information_rank) + " (information matrices' ranks)";
    }
    setStatus(invalid, RegistrationStatus::kInvalidInput,
              "too few correspondences: " + sum + " = " + std::to_string(form.effective_count) +
                  " (at least " + std::to_string(kMinimumEffectiveCount) + " needed)");
    return invalid;
  }
  if (!form.M.allFinite() || !form.source_centre.allFinite() || !form.target_centre.allFinite()) {
    setStatus(invalid, RegistrationStatus::kInvalidInput,
              "values too large: squared distances overflow double precision");
    return invalid;
  }
  return solveForm(form);
}

RegistrationResult Registration::solveForm(const QuadraticForm& form) {
  const auto start = std::chrono::steady_clock::now();
  auto elapsed_us = [&] {
    return std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start)
        .count();
  };
  const MarginalForm marginal = marginalizeTranslation(form, settings_.translation_tolerance);
  // No SDP to solve: the identity rotation with its optimal translation.
  auto degenerate = [&](std::string reason) {
    RegistrationResult result = resultFor(form, settings_.relaxation);
    result.t_target_source = optimalTranslation(form, marginal, result.R_target_source);
    result.cost = form.cost(result.R_target_source, result.t_target_source);
    result.lower_bound = 0.0;  // a sum of squares
    result.absolute_gap = result.cost - result.lower_bound;
    result.relative_gap = result.cost == 0.0 ? 0.0 : result.absolute_gap / result.cost;
    setStatus(result, RegistrationStatus::kDegenerate, std::move(reason));
    result.solve_time_us = elapsed_us();
    return result;
  };
  if (!marginal.translation_observable) return degenerate("translation not observable");
  const double scale = marginal.Q.norm();
  if (!(scale > 0.0) || !std::isfinite(scale)) {
    return degenerate("rotation not observable: the cost ignores it");
  }
  const Matrix10d Q = marginal.Q / scale;

  // Relaxation and SDP (D), in passes until one certifies. First to the looser tolerance from
  // the relaxation's start: polishing usually closes the gap from there (and that start saves
  // about one iteration in four). Then the same from the solver's default start, and last to
  // the full accuracy from the default start: on hard problems (near collinear points, certreg
  // soak) each of these certifies some that the others do not. Without a looser first
  // tolerance, one pass from the relaxation's start.
  SdpProblem problem = buildRelaxation(Q, settings_.relaxation);
  SdpSettings first_pass = settings_.sdp;
  first_pass.gap_tolerance = std::max(first_pass.gap_tolerance, settings_.sdp_first_tolerance);
  first_pass.feasibility_tolerance =
      std::max(first_pass.feasibility_tolerance, settings_.sdp_first_tolerance);
  first_pass.polish_tolerance = std::numeric_limits<double>::infinity();
  // The Olsson relaxation is seldom tight, and would mostly pay for every pass.
  const bool looser = settings_.relaxation == RelaxationType::kStrengthened &&
                      (first_pass.gap_tolerance > settings_.sdp.gap_tolerance ||
                       first_pass.feasibility_tolerance > settings_.sdp.feasibility_tolerance);
  RegistrationResult result;
  int iterations = 0;
  auto certifiedPass = [&](const SdpSettings& sdp_settings) {
    result = certifySolution(form, marginal, Q, scale, problem,
                             sdp_solver_.solve(problem, sdp_settings));
    iterations += result.iterations;
    return result.status == RegistrationStatus::kCertified;
  };
  if (!certifiedPass(looser ? first_pass : settings_.sdp) && looser) {
    problem.start_X.resize(0, 0);
    problem.start_y.resize(0);
    if (!certifiedPass(first_pass)) certifiedPass(settings_.sdp);
  }
  result.iterations = iterations;
  result.solve_time_us = elapsed_us();
  return result;
}

namespace {

// The rotation recovered from an SDP solution, its cost f(R) for the normalised Q, and the best
// estimated bound found for it.
struct Recovered {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  long double cost = std::numeric_limits<long double>::infinity();
  Bound bound;
};

// Whether the estimated bound would certify the cost, in the normalised units (it decides how
// far recovery and the uniqueness search go; the certificate itself is proved, certify()).
bool estimateCertifies(long double cost, const Bound& bound, const RegistrationSettings& settings) {
  if (!std::isfinite(static_cast<double>(cost))) return false;
  const long double gap = cost - bound.value;
  return gap <= settings.certify_relative_gap * cost || gap <= settings.certify_absolute_gap;
}

// Recovery (eq. 17): the null vector of Z*, dehomogenised, projected onto SO(3) and refined
// locally, with the multipliers polished for it; when that does not certify, the leading
// eigenvector of X* (the same at a tight optimum), else the linear solution and the identity,
// and the solver's own multipliers as well.
Recovered recoverRotation(const Matrix10d& Q, const SdpProblem& problem,
                          const SdpSolution& solution, const RegistrationSettings& settings) {
  const bool have_solution = solution.S.allFinite() && solution.X.allFinite();
  const bool have_multipliers = have_solution && solution.y.allFinite() &&
                                solution.y.size() == static_cast<Eigen::Index>(problem.A.size());
  Eigen::SelfAdjointEigenSolver<Matrix10d> eigen_Z;
  if (have_solution) eigen_Z.compute(Matrix10d(solution.S));
  Recovered recovered;
  auto consider = [&](const Eigen::Matrix3d& candidate) {
    const Eigen::Matrix3d R = refineRotation(Q, candidate, settings.refinement_iterations);
    const long double candidate_cost = evaluateExtended(Q, R);
    if (candidate_cost < recovered.cost) {
      recovered.cost = candidate_cost;
      recovered.R = R;
    }
  };
  // The bound for the current rotation (notes sec. 3), from the multipliers polished for it.
  auto polishedBound = [&] {
    Bound polished_bound;
    if (!have_multipliers) return polished_bound;
    const Vector10d r = homogeneousRotation(recovered.R);
    std::vector<Vector10d> near_null;
    const Vector10d r_unit = r.normalized();
    for (int i = 0; i < 10 && eigen_Z.eigenvalues()(i) <= kNearNullEigenvalue; ++i) {
      Vector10d u = eigen_Z.eigenvectors().col(i);
      u -= u.dot(r_unit) * r_unit;
      if (u.norm() > kNearNullOrthogonal) near_null.push_back(u.normalized());
    }
    const Eigen::VectorXd polished = polishMultipliers(Q, problem, solution.y, r, near_null);
    if (polished.allFinite()) polished_bound = estimatedBound(Q, problem, polished);
    return polished_bound;
  };
  if (have_solution) {
    if (const auto R = dehomogenise(eigen_Z.eigenvectors().col(0))) consider(*R);
  }
  recovered.bound = polishedBound();
  if (estimateCertifies(recovered.cost, recovered.bound, settings)) return recovered;
  bool have_candidate = std::isfinite(static_cast<double>(recovered.cost));
  if (have_solution) {
    const Eigen::SelfAdjointEigenSolver<Matrix10d> eigen_X(Matrix10d(solution.X));
    if (const auto R = dehomogenise(eigen_X.eigenvectors().col(9))) {
      consider(*R);
      have_candidate = true;
    }
  }
  if (!have_candidate) {
    if (const auto R = linearRotation(Q)) consider(*R);
    consider(Eigen::Matrix3d::Identity());
  }
  recovered.bound = polishedBound();
  if (have_multipliers) {
    const Bound solver_bound = estimatedBound(Q, problem, solution.y);
    if (solver_bound.value > recovered.bound.value) recovered.bound = solver_bound;
  }
  return recovered;
}

enum class Uniqueness { kUnique, kSecondNullDirection, kTiedRotation };

// Not unique: another rotation reaches the optimal cost within the certificate's tolerance.
// Searched for when Z has a second null direction (alone not enough: strict complementarity
// may fail at a unique optimum, and noise-free problems have many), and when the bound does
// not certify: at two tied minima Z* has two null directions, but an SDP solved to 1e-9 may
// leave the second eigenvalue above the tolerance. When the search finds a cheaper rotation
// instead (a loose relaxation), that one becomes the pose, and the search runs once more around
// it: the pose's own tied twin decides uniqueness, not the dearer rotation it replaced. Of two
// tied rotations the pose is the cheaper.
Uniqueness checkUniqueness(const Matrix10d& Q, const RegistrationSettings& settings,
                           Recovered& recovered) {
  const double cost_tolerance =
      std::max(settings.certify_relative_gap * static_cast<double>(recovered.cost),
               settings.certify_absolute_gap);
  const bool second_null_direction =
      recovered.bound.second_eigenvalue <= settings.degeneracy_tolerance;
  if (!settings.check_uniqueness || !std::isfinite(static_cast<double>(recovered.bound.value)) ||
      (!second_null_direction && estimateCertifies(recovered.cost, recovered.bound, settings))) {
    return Uniqueness::kUnique;
  }
  for (int search = 0; search < kUniquenessSearches; ++search) {
    const auto other = cheapestDistinctRotation(Q, recovered.R, settings.refinement_iterations);
    if (!other) break;
    const long double other_cost = evaluateExtended(Q, *other);
    if (other_cost > recovered.cost + cost_tolerance) break;
    const bool cheaper = other_cost < recovered.cost - cost_tolerance;
    if (other_cost < recovered.cost) {
      recovered.R = *other;
      recovered.cost = other_cost;
    }
    if (cheaper) continue;
    // Tied within the tolerance (the pose now the cheaper of the two).
    return second_null_direction ? Uniqueness::kSecondNullDirection : Uniqueness::kTiedRotation;
  }
  return Uniqueness::kUnique;
}

// The status from the uniqueness search, the proved certificate and the solver's status.
void classify(Uniqueness uniqueness, SdpStatus sdp_status, RegistrationResult& result) {
  if (uniqueness != Uniqueness::kUnique) {
    result.certified_by = CertifiedBy::kNone;
    setStatus(result, RegistrationStatus::kDegenerate,
              uniqueness == Uniqueness::kSecondNullDirection
                  ? "rotation not unique: second eigenvalue of Z is about zero"
                  : "rotation not unique: a distinct rotation reaches the same cost");
  } else if (result.certified_by != CertifiedBy::kNone) {
    setStatus(result, RegistrationStatus::kCertified, "");
  } else if (sdp_status == SdpStatus::kNumericalFailure ||
             sdp_status == SdpStatus::kPrimalInfeasible ||
             sdp_status == SdpStatus::kDualInfeasible) {
    setStatus(result, RegistrationStatus::kSolverFailed,
              std::string("SDP solver failed: ") + toString(sdp_status));
  } else {
    setStatus(result, RegistrationStatus::kNotCertified,
              "relaxation not tight: the lower bound leaves a relative gap of " +
                  std::to_string(result.relative_gap));
  }
}

}  // namespace

RegistrationResult Registration::certifySolution(const QuadraticForm& form,
                                                 const MarginalForm& marginal, const Matrix10d& Q,
                                                 double scale, const SdpProblem& problem,
                                                 const SdpSolution& solution) const {
  RegistrationResult result = resultFor(form, settings_.relaxation);
  result.iterations = solution.iterations;
  result.sdp_status = solution.status;
  if (solution.status == SdpStatus::kInvalidProblem) {  // buildRelaxation's never is
    setStatus(result, RegistrationStatus::kSolverFailed, "SDP solver failed: invalid_problem");
    return result;
  }
  Recovered recovered = recoverRotation(Q, problem, solution, settings_);
  const Uniqueness uniqueness = checkUniqueness(Q, settings_, recovered);
  result.R_target_source = recovered.R;
  result.t_target_source = optimalTranslation(form, marginal, recovered.R);
  result.min_eigenvalue = static_cast<double>(recovered.bound.min_eigenvalue) * scale;
  result.second_eigenvalue = static_cast<double>(recovered.bound.second_eigenvalue) * scale;
  result.cost = static_cast<double>(recovered.cost) * scale;
  certify(form, marginal, problem, recovered.bound.y, scale, recovered.bound.min_eigenvalue,
          result);
  classify(uniqueness, solution.status, result);
  return result;
}

void Registration::certify(const QuadraticForm& form, const MarginalForm& marginal,
                           const SdpProblem& problem, const Eigen::VectorXd& y, double scale,
                           long double min_eigenvalue, RegistrationResult& result) const {
  // The proved bounds (docs/certificate.md): an upper bound on the pose's exact cost and a lower
  // bound on f* from the multipliers in M's units; any multipliers give a valid bound.
  const long double upper =
      provedCostUpperBound(form, result.R_target_source, result.t_target_source);
  long double lower = -std::numeric_limits<long double>::infinity();
  if (y.size() == static_cast<Eigen::Index>(problem.A.size()) && y.allFinite()) {
    const Eigen::VectorXd y_scaled = y * scale;
    lower = provedLowerBound(form, marginal, problem.A, y_scaled,
                             std::max(0.0L, -min_eigenvalue) * static_cast<long double>(scale));
  }
  // f* <= the pose's cost, so a lower bound clamped to the computed cost stays valid.
  lower = std::min({lower, upper, static_cast<long double>(result.cost)});
  const long double gap = upper - lower;
  result.lower_bound = static_cast<double>(lower);
  result.absolute_gap = static_cast<double>(gap);
  result.relative_gap = upper > 0.0L ? static_cast<double>(gap / upper)
                                     : (gap > 0.0L ? std::numeric_limits<double>::infinity() : 0.0);
  result.certified_by = CertifiedBy::kNone;
  if (!std::isfinite(static_cast<double>(gap))) return;
  if (gap <= settings_.certify_relative_gap * upper) {
    result.certified_by = CertifiedBy::kRelativeGap;
  } else if (gap <= settings_.certify_absolute_gap * static_cast<long double>(scale)) {
    result.certified_by = CertifiedBy::kAbsoluteFloor;
  }
}

}  // namespace certreg
