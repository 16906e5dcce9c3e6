#include "pose_recovery.hpp"

#include <Eigen/Eigenvalues>
#include <cmath>
#include <vector>

#include "certreg/local_search.hpp"
#include "certreg/so3.hpp"
#include "form_internals.hpp"
#include "recovery.hpp"

namespace certreg {

namespace {

constexpr double kNearNullEigenvalue = 1e-8;  // of the normalised Z, for polishing
// A near-null direction is kept for polishing when this much of it is orthogonal to r~.
constexpr double kNearNullOrthogonal = 0.5;
// The uniqueness search: once around the pose, once more if it found a cheaper rotation.
constexpr int kUniquenessSearches = 2;

}  // namespace

bool estimateCertifies(long double cost, const Bound& bound, const RegistrationSettings& settings) {
  if (!std::isfinite(static_cast<double>(cost))) return false;
  const long double gap = cost - bound.value;
  return gap <= settings.certify_relative_gap * cost || gap <= settings.certify_absolute_gap;
}

Recovered recoverRotation(const Matrix10d& Q, const SdpProblem& problem,
                          const SdpSolution& solution, const RegistrationSettings& settings) {
  const bool have_solution = solution.S.allFinite() && solution.X.allFinite();
  const bool have_multipliers = have_solution && solution.y.allFinite() &&
                                solution.y.size() == static_cast<Eigen::Index>(problem.A.size());
  // Z's eigendecomposition, made when first needed: the rank-one shortcut below does without.
  Eigen::SelfAdjointEigenSolver<Matrix10d> eigen_Z;
  bool have_eigen_Z = false;
  auto eigenZ = [&]() -> const Eigen::SelfAdjointEigenSolver<Matrix10d>& {
    if (!have_eigen_Z) eigen_Z.compute(Matrix10d(solution.S));
    have_eigen_Z = true;
    return eigen_Z;
  };
  Recovered recovered;
  auto consider = [&](const Eigen::Matrix3d& candidate) {
    const Eigen::Matrix3d R = refineRotation(Q, candidate, settings.refinement_iterations);
    const long double candidate_cost = evaluateExtended(Q, R);
    if (candidate_cost < recovered.cost) {
      recovered.cost = candidate_cost;
      recovered.R = R;
    }
  };
  // The bound for the current rotation (notes sec. 3), from the multipliers polished for it;
  // with_near_null: keeping Z's near-null directions (which needs Z's eigendecomposition).
  auto polishedBound = [&](bool with_near_null) {
    Bound polished_bound;
    if (!have_multipliers) return polished_bound;
    const Vector10d r = homogeneousRotation(recovered.R);
    std::vector<Vector10d> near_null;
    const Vector10d r_unit = r.normalized();
    for (int i = 0; with_near_null && i < 10 && eigenZ().eigenvalues()(i) <= kNearNullEigenvalue;
         ++i) {
      Vector10d u = eigenZ().eigenvectors().col(i);
      u -= u.dot(r_unit) * r_unit;
      if (u.norm() > kNearNullOrthogonal) near_null.push_back(u.normalized());
    }
    const Eigen::VectorXd polished = polishMultipliers(Q, problem, solution.y, r, near_null);
    if (polished.allFinite()) polished_bound = estimatedBound(Q, problem, polished);
    return polished_bound;
  };
  // The rank-one polish leaves X = v v^T: its last column is r~ up to scale, the null vector
  // of S that the eigendecomposition would give. When that pose certifies, Z's
  // eigendecomposition is not needed.
  if (have_solution && solution.polished) {
    if (const auto R = dehomogenise(solution.X.col(kHomogeneousIndex))) {
      consider(*R);
      recovered.bound = polishedBound(false);
      if (estimateCertifies(recovered.cost, recovered.bound, settings)) return recovered;
    }
  }
  if (have_solution) {
    if (const auto R = dehomogenise(eigenZ().eigenvectors().col(0))) consider(*R);
  }
  recovered.bound = polishedBound(true);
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
  recovered.bound = polishedBound(true);
  if (have_multipliers) {
    const Bound solver_bound = estimatedBound(Q, problem, solution.y);
    if (solver_bound.value > recovered.bound.value) recovered.bound = solver_bound;
  }
  return recovered;
}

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

Recovered warmRotation(const Matrix10d& Q, const SdpProblem& problem,
                       const Eigen::Matrix3d& R_start, const Eigen::VectorXd& y_start,
                       const RegistrationSettings& settings) {
  Recovered recovered;
  recovered.R = refineRotation(Q, R_start, settings.refinement_iterations);
  recovered.cost = evaluateExtended(Q, recovered.R);
  const Eigen::VectorXd polished =
      polishMultipliers(Q, problem, y_start, homogeneousRotation(recovered.R), {});
  if (polished.allFinite()) recovered.bound = estimatedBound(Q, problem, polished);
  return recovered;
}

}  // namespace certreg
