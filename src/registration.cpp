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
#include "pose_recovery.hpp"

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

constexpr int kMinimumEffectiveCount = 7;  // paper sec. 5, after Ramalingam and Taguchi

}  // namespace

Registration::Registration(RegistrationSettings settings)
    : settings_(settings), sdp_solver_(settings.sdp) {
  constraints_.A = relaxationConstraints(settings_.relaxation);
}

RegistrationResult solve(const std::vector<Correspondence>& correspondences,
                         const RegistrationSettings& settings) {
  return Registration(settings).solve(correspondences);
}

std::optional<QuadraticForm> Registration::accumulate(
    const std::vector<Correspondence>& correspondences, RegistrationResult& invalid) const {
  invalid.relaxation = settings_.relaxation;
  invalid.status = RegistrationStatus::kInvalidInput;
  if (correspondences.empty()) {
    invalid.reason = "no correspondences";
    return std::nullopt;
  }
  // Validation and the centroids in one pass over the data.
  CentroidSum centroids(correspondences.size());
  for (std::size_t i = 0; i < correspondences.size(); ++i) {
    const Correspondence& c = correspondences[i];
    if (const CorrespondenceError error = validateCorrespondence(c);
        error != CorrespondenceError::kNone) {
      invalid.offending_index = i;
      invalid.reason = toString(error);
      return std::nullopt;
    }
    centroids.add(c);
  }
  QuadraticFormAccumulator accumulator(centroids.source, centroids.target);
  accumulator.add(correspondences);
  return accumulator.form();
}

bool Registration::acceptable(const QuadraticForm& form, RegistrationResult& invalid) const {
  invalid = resultFor(form, settings_.relaxation);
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
    return false;
  }
  if (!form.M.allFinite() || !form.source_centre.allFinite() || !form.target_centre.allFinite()) {
    setStatus(invalid, RegistrationStatus::kInvalidInput,
              "values too large: squared distances overflow double precision");
    return false;
  }
  return true;
}

RegistrationResult Registration::solve(const std::vector<Correspondence>& correspondences) {
  return solveCorrespondences(correspondences, nullptr);
}

RegistrationResult Registration::solve(const std::vector<Correspondence>& correspondences,
                                       const RegistrationResult& previous) {
  return solveCorrespondences(correspondences, &previous);
}

RegistrationResult Registration::solveCorrespondences(
    const std::vector<Correspondence>& correspondences, const RegistrationResult* previous) {
  const auto start = std::chrono::steady_clock::now();
  RegistrationResult result;
  const std::optional<QuadraticForm> form = accumulate(correspondences, result);
  if (form && acceptable(*form, result)) result = solveForm(*form, previous);
  // The whole call's time, the accumulation included.
  result.solve_time_us =
      std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start).count();
  return result;
}

RegistrationResult Registration::solve(const QuadraticForm& form) {
  RegistrationResult invalid;
  return acceptable(form, invalid) ? solveForm(form, nullptr) : invalid;
}

RegistrationResult Registration::solve(const QuadraticForm& form,
                                       const RegistrationResult& previous) {
  RegistrationResult invalid;
  return acceptable(form, invalid) ? solveForm(form, &previous) : invalid;
}

RegistrationResult Registration::solveForm(const QuadraticForm& form,
                                           const RegistrationResult* previous) {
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
  if (previous) {
    if (std::optional<RegistrationResult> warm =
            warmCertified(form, marginal, Q, scale, *previous)) {
      warm->solve_time_us = elapsed_us();
      return *std::move(warm);
    }
  }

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

// The pose, its cost and Z's eigenvalues in the caller's units, from a recovered rotation.
void setPose(const QuadraticForm& form, const MarginalForm& marginal, const Recovered& recovered,
             double scale, RegistrationResult& result) {
  result.R_target_source = recovered.R;
  result.t_target_source = optimalTranslation(form, marginal, recovered.R);
  result.min_eigenvalue = static_cast<double>(recovered.bound.min_eigenvalue) * scale;
  result.second_eigenvalue = static_cast<double>(recovered.bound.second_eigenvalue) * scale;
  result.cost = static_cast<double>(recovered.cost) * scale;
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
  setPose(form, marginal, recovered, scale, result);
  certify(form, marginal, problem, recovered.bound.y, scale, recovered.bound.min_eigenvalue,
          result);
  classify(uniqueness, solution.status, result);
  return result;
}

std::optional<RegistrationResult> Registration::warmCertified(
    const QuadraticForm& form, const MarginalForm& marginal, const Matrix10d& Q, double scale,
    const RegistrationResult& previous) const {
  if (previous.relaxation != settings_.relaxation ||
      previous.multipliers.size() != static_cast<Eigen::Index>(constraints_.A.size()) ||
      !previous.multipliers.allFinite() || !previous.R_target_source.allFinite()) {
    return std::nullopt;
  }
  const Recovered recovered = warmRotation(Q, constraints_, previous.R_target_source,
                                           previous.multipliers / scale, settings_);
  // checkUniqueness's condition for no search: the estimate certifies and lambda_2(Z) is clear.
  if (!estimateCertifies(recovered.cost, recovered.bound, settings_) ||
      recovered.bound.second_eigenvalue <= settings_.degeneracy_tolerance) {
    return std::nullopt;
  }
  RegistrationResult result = resultFor(form, settings_.relaxation);
  setPose(form, marginal, recovered, scale, result);
  certify(form, marginal, constraints_, recovered.bound.y, scale, recovered.bound.min_eigenvalue,
          result);
  if (result.certified_by == CertifiedBy::kNone) return std::nullopt;
  result.sdp_status = SdpStatus::kOptimal;
  result.warm_started = true;
  classify(Uniqueness::kUnique, result.sdp_status, result);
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
    result.multipliers = y * scale;
    lower = provedLowerBound(form, marginal, problem.A, result.multipliers,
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
