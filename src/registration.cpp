#include "certreg/registration.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/QR>
#include <chrono>
#include <cmath>
#include <limits>

#include "certificate.hpp"
#include "certreg/so3.hpp"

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

double evaluate(const Matrix10d& Q, const Eigen::Matrix3d& R) {
  const Vector10d r = homogeneousRotation(R);
  return r.dot(Q * r);
}

// The same in extended precision, for the certificate.
long double evaluateExtended(const Matrix10d& Q, const Eigen::Matrix3d& R) {
  const Eigen::Matrix<long double, 10, 1> r = homogeneousRotation(R).cast<long double>();
  return r.dot(Q.cast<long double>() * r);
}

// ||grad f(R exp([w]x))|| at w = 0.
double gradientNorm(const Matrix10d& Q, const Eigen::Matrix3d& R) {
  const Eigen::Matrix<double, 9, 1> g = (Q * homogeneousRotation(R)).head<9>();
  Eigen::Vector3d gradient;
  for (int a = 0; a < 3; ++a) {
    const Eigen::Matrix3d RE = R * skew(Eigen::Vector3d::Unit(a));
    gradient(a) = 2.0 * Eigen::Map<const Eigen::Matrix<double, 9, 1>>(RE.data()).dot(g);
  }
  return gradient.norm();
}

Eigen::Matrix3d unvec(const Eigen::Ref<const Eigen::Matrix<double, 9, 1>>& r) {
  return Eigen::Map<const Eigen::Matrix3d>(r.data());
}

// Candidate rotation from a vector approximately proportional to r~ = [vec(R); 1].
std::optional<Eigen::Matrix3d> dehomogenise(const Vector10d& v) {
  if (!v.allFinite() || std::abs(v(9)) <= 1e-8 * v.norm()) return std::nullopt;
  return projectToSO3(unvec(v.head<9>() / v(9)));
}

using Matrix10ld = Eigen::Matrix<long double, 10, 10>;

// The bound gamma + 4 min(0, lambda_min(Z)) of some multipliers y, estimated: f(R) = gamma +
// r~^T Z r~ for every rotation, since ||r~||^2 = 4 (notes sec. 3); Z formed in extended
// precision, its spectrum computed in double. It ranks candidates; the certificate proves its
// own bound from the chosen y (provedLowerBound).
struct Bound {
  long double value = -std::numeric_limits<long double>::infinity();
  long double min_eigenvalue = 0.0L;
  long double second_eigenvalue = 0.0L;
  Eigen::VectorXd y;
};

Bound estimatedBound(const Matrix10d& Q, const SdpProblem& problem, const Eigen::VectorXd& y) {
  Matrix10ld Z = Q.cast<long double>();
  for (std::size_t k = 0; k < problem.A.size(); ++k) {
    const long double yk = y(static_cast<Eigen::Index>(k));
    for (const SparseSymmetricMatrix::Entry& e : problem.A[k].entries) {
      Z(e.row, e.col) -= yk * e.value;
      if (e.row != e.col) Z(e.col, e.row) -= yk * e.value;
    }
  }
  // The homogenisation constraint was subtracted above as -gamma e10 e10^T.
  const Eigen::SelfAdjointEigenSolver<Matrix10d> eigen(Z.cast<double>(), Eigen::EigenvaluesOnly);
  Bound bound;
  bound.min_eigenvalue = eigen.eigenvalues()(0);
  bound.second_eigenvalue = eigen.eigenvalues()(1);
  bound.value = y(y.size() - 1) + 4.0L * std::min(0.0L, bound.min_eigenvalue);
  bound.y = y;
  return bound;
}

// Dual polishing (notes sec. 3): the least-norm correction of the multipliers that puts r~ in
// the null space of Z(y), i.e. sum_k y_k A_k r~ = Q r~, so that gamma = f(R). Directions u
// (orthogonal to r~) along which Z is already about singular keep their Rayleigh quotient,
// u^T dZ u = 0, so that the correction does not push them negative.
Eigen::VectorXd polishMultipliers(const Matrix10d& Q, const SdpProblem& problem,
                                  const Eigen::VectorXd& y, const Vector10d& r,
                                  const std::vector<Vector10d>& near_null) {
  const Eigen::Index m = y.size();
  const Eigen::Index rows = 10 + static_cast<Eigen::Index>(near_null.size());
  Eigen::MatrixXd B = Eigen::MatrixXd::Zero(rows, m);
  Eigen::VectorXd residual = Eigen::VectorXd::Zero(rows);
  for (Eigen::Index k = 0; k < m; ++k) {
    const SparseSymmetricMatrix& A = problem.A[static_cast<std::size_t>(k)];
    for (const SparseSymmetricMatrix::Entry& e : A.entries) {
      B(e.row, k) += e.value * r(e.col);
      if (e.row != e.col) B(e.col, k) += e.value * r(e.row);
    }
    for (std::size_t j = 0; j < near_null.size(); ++j) {
      B(10 + static_cast<Eigen::Index>(j), k) = A.dot(near_null[j] * near_null[j].transpose());
    }
  }
  residual.head<10>() = Q * r - B.topRows<10>() * y;
  return y + B.completeOrthogonalDecomposition().solve(residual);
}

// The cheapest rotation at least a milliradian away from R_optimal that a local search from the
// 24 rotations of the cube's symmetry group reaches; empty when every start returns to it.
std::optional<Eigen::Matrix3d> cheapestDistinctRotation(const Matrix10d& Q,
                                                        const Eigen::Matrix3d& R_optimal,
                                                        int refinement_iterations) {
  std::optional<Eigen::Matrix3d> cheapest;
  double cheapest_cost = std::numeric_limits<double>::infinity();
  for (int permutation = 0; permutation < 6; ++permutation) {
    static constexpr int kAxes[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2},
                                        {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
    for (int signs = 0; signs < 8; ++signs) {
      Eigen::Matrix3d start = Eigen::Matrix3d::Zero();
      for (int i = 0; i < 3; ++i) start(i, kAxes[permutation][i]) = (signs >> i) & 1 ? -1.0 : 1.0;
      if (start.determinant() < 0.0) continue;
      const Eigen::Matrix3d R = refineRotation(Q, start, refinement_iterations);
      const double cost = evaluate(Q, R);
      if (geodesicAngle(R, R_optimal) > 1e-3 && cost < cheapest_cost) {
        cheapest = R;
        cheapest_cost = cost;
      }
    }
  }
  return cheapest;
}

}  // namespace

Eigen::Matrix3d refineRotation(const Matrix10d& Q, const Eigen::Matrix3d& R_initial,
                               int max_iterations) {
  const Eigen::Matrix<double, 9, 9> Q_rr = Q.topLeftCorner<9, 9>();
  Eigen::Matrix3d R = R_initial;
  double cost = evaluate(Q, R);
  const double cost_resolution = 64.0 * std::numeric_limits<double>::epsilon() * Q.norm();
  for (int iteration = 0; iteration < max_iterations; ++iteration) {
    // f(R exp([w]x)): gradient 2 J^T g and Hessian 2 J^T Q_rr J + 2 g^T d2r, with
    // J_a = vec(R [e_a]x), d2r_ab = vec(R ([e_a]x [e_b]x + [e_b]x [e_a]x) / 2), g = (Q r~)_{1:9}.
    const Vector10d r = homogeneousRotation(R);
    const Eigen::Matrix<double, 9, 1> g = (Q * r).head<9>();
    Eigen::Matrix3d generators[3];
    Eigen::Matrix<double, 9, 3> J;
    for (int a = 0; a < 3; ++a) {
      generators[a] = skew(Eigen::Vector3d::Unit(a));
      const Eigen::Matrix3d RE = R * generators[a];
      J.col(a) = Eigen::Map<const Eigen::Matrix<double, 9, 1>>(RE.data());
    }
    const Eigen::Vector3d gradient = 2.0 * J.transpose() * g;
    Eigen::Matrix3d hessian = 2.0 * J.transpose() * Q_rr * J;
    for (int a = 0; a < 3; ++a) {
      for (int b = 0; b < 3; ++b) {
        const Eigen::Matrix3d second =
            0.5 * R * (generators[a] * generators[b] + generators[b] * generators[a]);
        hessian(a, b) += 2.0 * Eigen::Map<const Eigen::Matrix<double, 9, 1>>(second.data()).dot(g);
      }
    }
    // Levenberg safeguard when the Hessian is not positive definite.
    const double smallest =
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(hessian, Eigen::EigenvaluesOnly)
            .eigenvalues()(0);
    const double scale = std::max(hessian.norm(), std::numeric_limits<double>::min());
    if (smallest <= 1e-12 * scale) hessian.diagonal().array() += 1e-6 * scale - smallest;
    Eigen::Vector3d step = -hessian.ldlt().solve(gradient);
    // Accept a step that lowers the cost or, where the cost no longer resolves the change
    // (near a zero-cost optimum), one that does not raise it and shrinks the gradient. Steps
    // below 1e-15 rad move R by rounding only and are not tried (the 20 halvings down to them at
    // the optimum took a fifth of a whole solve at m = 10).
    bool accepted = false;
    for (int halving = 0; halving < 20 && step.allFinite() && step.norm() >= 1e-15;
         ++halving, step *= 0.5) {
      const Eigen::Matrix3d candidate = projectToSO3(R * expSO3(step));
      const double candidate_cost = evaluate(Q, candidate);
      if (candidate_cost < cost || (candidate_cost <= cost + cost_resolution &&
                                    gradientNorm(Q, candidate) < gradient.norm())) {
        accepted = true;
        R = candidate;
        cost = candidate_cost;
        break;
      }
    }
    if (!accepted) break;
  }
  return R;
}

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
  // Validation and the centroids (as centroids() computes them) in one pass over the data.
  Eigen::Vector3d source_centroid = Eigen::Vector3d::Zero();
  Eigen::Vector3d target_centroid = Eigen::Vector3d::Zero();
  const double inverse_count = 1.0 / static_cast<double>(correspondences.size());
  for (std::size_t i = 0; i < correspondences.size(); ++i) {
    const Correspondence& c = correspondences[i];
    if (const auto problem = validateCorrespondence(c)) {
      result.offending_index = i;
      result.reason = *problem;
      return result;
    }
    source_centroid += inverse_count * c.source_point;
    target_centroid += inverse_count * c.target_point;
  }
  QuadraticFormAccumulator accumulator(source_centroid, target_centroid);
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

RegistrationResult Registration::certifySolution(const QuadraticForm& form,
                                                 const MarginalForm& marginal, const Matrix10d& Q,
                                                 double scale, const SdpProblem& problem,
                                                 const SdpSolution& solution) const {
  RegistrationResult result = resultFor(form, settings_.relaxation);
  auto finish = [&](RegistrationStatus status, std::string reason) {
    setStatus(result, status, std::move(reason));
    return result;
  };
  result.iterations = solution.iterations;
  result.sdp_status = solution.status;
  if (solution.status == SdpStatus::kInvalidProblem) {  // buildRelaxation's never is
    return finish(RegistrationStatus::kSolverFailed, "SDP solver failed: invalid_problem");
  }

  // Recovery (eq. 17): the null vector of Z*, dehomogenised, projected onto SO(3) and refined
  // locally; the leading eigenvector of X* (the same at a tight optimum) is the other candidate,
  // tried when the first is not certified.
  const bool have_solution = solution.S.allFinite() && solution.X.allFinite();
  const bool have_multipliers = have_solution && solution.y.allFinite() &&
                                solution.y.size() == static_cast<Eigen::Index>(problem.A.size());
  Eigen::SelfAdjointEigenSolver<Matrix10d> eigen_Z;
  if (have_solution) eigen_Z.compute(Matrix10d(solution.S));
  long double cost = std::numeric_limits<long double>::infinity();
  auto consider = [&](const Eigen::Matrix3d& candidate) {
    const Eigen::Matrix3d R = refineRotation(Q, candidate, settings_.refinement_iterations);
    const long double candidate_cost = evaluateExtended(Q, R);
    if (candidate_cost < cost) {
      cost = candidate_cost;
      result.R_target_source = R;
    }
  };
  // The bound for the current rotation (notes sec. 3), from the multipliers polished for it.
  auto polishedBound = [&] {
    Bound polished_bound;
    if (!have_multipliers) return polished_bound;
    const Vector10d r = homogeneousRotation(result.R_target_source);
    std::vector<Vector10d> near_null;
    const Vector10d r_unit = r.normalized();
    for (int i = 0; i < 10 && eigen_Z.eigenvalues()(i) <= kNearNullEigenvalue; ++i) {
      Vector10d u = eigen_Z.eigenvectors().col(i);
      u -= u.dot(r_unit) * r_unit;
      if (u.norm() > 0.5) near_null.push_back(u.normalized());
    }
    const Eigen::VectorXd polished = polishMultipliers(Q, problem, solution.y, r, near_null);
    if (polished.allFinite()) polished_bound = estimatedBound(Q, problem, polished);
    return polished_bound;
  };
  auto certifies = [&](const Bound& candidate_bound) {
    if (!std::isfinite(static_cast<double>(cost))) return false;
    const long double gap = cost - candidate_bound.value;
    return gap <= settings_.certify_relative_gap * cost || gap <= settings_.certify_absolute_gap;
  };
  if (have_solution) {
    if (const auto R = dehomogenise(eigen_Z.eigenvectors().col(0))) consider(*R);
  }
  Bound bound = polishedBound();
  if (!certifies(bound)) {
    // Not certified yet: the other candidates, then the solver's own multipliers as well.
    bool have_candidate = std::isfinite(static_cast<double>(cost));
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
    bound = polishedBound();
    if (have_multipliers) {
      const Bound solver_bound = estimatedBound(Q, problem, solution.y);
      if (solver_bound.value > bound.value) bound = solver_bound;
    }
  }
  result.t_target_source = optimalTranslation(form, marginal, result.R_target_source);

  // Not unique: another rotation reaches the optimal cost within the certificate's tolerance.
  // Searched for when Z has a second null direction (alone not enough: strict complementarity
  // may fail at a unique optimum, and noise-free problems have many), and when the bound does
  // not certify: at two tied minima Z* has two null directions, but an SDP solved to 1e-9 may
  // leave the second eigenvalue above the tolerance. When the search finds a cheaper rotation
  // instead (a loose relaxation), that one is the pose, and the search runs once more around it:
  // the pose's own tied twin decides uniqueness, not the dearer rotation it replaced.
  const double cost_tolerance = std::max(settings_.certify_relative_gap * static_cast<double>(cost),
                                         settings_.certify_absolute_gap);
  const bool second_null_direction = bound.second_eigenvalue <= settings_.degeneracy_tolerance;
  bool rotation_unique = true;
  if (settings_.check_uniqueness && std::isfinite(static_cast<double>(bound.value)) &&
      (second_null_direction || !certifies(bound))) {
    for (int search = 0; search < 2; ++search) {
      const auto other =
          cheapestDistinctRotation(Q, result.R_target_source, settings_.refinement_iterations);
      if (!other) break;
      const long double other_cost = evaluateExtended(Q, *other);
      if (other_cost < cost - cost_tolerance) {
        result.R_target_source = *other;
        result.t_target_source = optimalTranslation(form, marginal, *other);
        cost = other_cost;
        continue;
      }
      rotation_unique = other_cost > cost + cost_tolerance;
      break;
    }
  }
  result.min_eigenvalue = static_cast<double>(bound.min_eigenvalue) * scale;
  result.second_eigenvalue = static_cast<double>(bound.second_eigenvalue) * scale;
  result.cost = static_cast<double>(cost) * scale;
  certify(form, marginal, problem, bound.y, scale, bound.min_eigenvalue, result);
  if (!rotation_unique) {
    result.certified_by = CertifiedBy::kNone;
    return finish(RegistrationStatus::kDegenerate,
                  second_null_direction
                      ? "rotation not unique: second eigenvalue of Z is about zero"
                      : "rotation not unique: a distinct rotation reaches the same cost");
  }
  if (result.certified_by != CertifiedBy::kNone) return finish(RegistrationStatus::kCertified, "");
  const bool solver_failed = solution.status == SdpStatus::kNumericalFailure ||
                             solution.status == SdpStatus::kPrimalInfeasible ||
                             solution.status == SdpStatus::kDualInfeasible;
  if (solver_failed) {
    return finish(RegistrationStatus::kSolverFailed,
                  std::string("SDP solver failed: ") + toString(solution.status));
  }
  return finish(RegistrationStatus::kNotCertified,
                "relaxation not tight: the lower bound leaves a relative gap of " +
                    std::to_string(result.relative_gap));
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

std::optional<Eigen::Matrix3d> linearRotation(const Matrix10d& Q) {
  const Eigen::Matrix<double, 9, 1> r_free =
      -Q.topLeftCorner<9, 9>().completeOrthogonalDecomposition().solve(Q.topRightCorner<9, 1>());
  if (!r_free.allFinite()) return std::nullopt;
  return projectToSO3(unvec(r_free));
}

}  // namespace certreg
