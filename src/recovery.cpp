#include "recovery.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <cmath>
#include <limits>

#include "certreg/local_search.hpp"
#include "certreg/so3.hpp"
#include "form_internals.hpp"

namespace certreg {

namespace {

// dehomogenise: a vector whose last entry is below this fraction of its norm is no rotation.
constexpr double kHomogeneousFloor = 1e-8;
// cheapestDistinctRotation: rotations closer than this (radians) are the same one.
constexpr double kDistinctAngle = 1e-3;
// refineRotation: costs within this many eps of ||Q|| are not told apart; a Hessian whose
// smallest eigenvalue is below kHessianFloor of its norm is shifted to kLevenbergShift of it;
// steps are halved at most kHalvings times, and steps below kSmallestStep radians move R by
// rounding only (trying them at the optimum took a fifth of a whole solve at m = 10).
constexpr double kCostResolution = 64.0;
constexpr double kHessianFloor = 1e-12;
constexpr double kLevenbergShift = 1e-6;
constexpr int kHalvings = 20;
constexpr double kSmallestStep = 1e-15;

Eigen::Matrix3d unvec(const Eigen::Ref<const Eigen::Matrix<double, 9, 1>>& r) {
  return Eigen::Map<const Eigen::Matrix3d>(r.data());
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

}  // namespace

double evaluate(const Matrix10d& Q, const Eigen::Matrix3d& R) {
  const Vector10d r = homogeneousRotation(R);
  return r.dot(Q * r);
}

long double evaluateExtended(const Matrix10d& Q, const Eigen::Matrix3d& R) {
  const Eigen::Matrix<long double, 10, 1> r = homogeneousRotation(R).cast<long double>();
  return r.dot(Q.cast<long double>() * r);
}

std::optional<Eigen::Matrix3d> dehomogenise(const Vector10d& v) {
  if (!v.allFinite() || std::abs(v(kHomogeneousIndex)) <= kHomogeneousFloor * v.norm())
    return std::nullopt;
  return projectToSO3(unvec(v.head<9>() / v(kHomogeneousIndex)));
}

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
      if (geodesicAngle(R, R_optimal) > kDistinctAngle && cost < cheapest_cost) {
        cheapest = R;
        cheapest_cost = cost;
      }
    }
  }
  return cheapest;
}

Eigen::Matrix3d refineRotation(const Matrix10d& Q, const Eigen::Matrix3d& R_initial,
                               int max_iterations) {
  const Eigen::Matrix<double, 9, 9> Q_rr = Q.topLeftCorner<9, 9>();
  Eigen::Matrix3d R = R_initial;
  double cost = evaluate(Q, R);
  const double cost_resolution =
      kCostResolution * std::numeric_limits<double>::epsilon() * Q.norm();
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
    if (smallest <= kHessianFloor * scale) {
      hessian.diagonal().array() += kLevenbergShift * scale - smallest;
    }
    Eigen::Vector3d step = -hessian.ldlt().solve(gradient);
    // Accept a step that lowers the cost or, where the cost no longer resolves the change
    // (near a zero-cost optimum), one that does not raise it and shrinks the gradient.
    bool accepted = false;
    for (int halving = 0; halving < kHalvings && step.allFinite() && step.norm() >= kSmallestStep;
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

std::optional<Eigen::Matrix3d> linearRotation(const Matrix10d& Q) {
  const Eigen::Matrix<double, 9, 1> r_free =
      -Q.topLeftCorner<9, 9>().completeOrthogonalDecomposition().solve(Q.topRightCorner<9, 1>());
  if (!r_free.allFinite()) return std::nullopt;
  return projectToSO3(unvec(r_free));
}

}  // namespace certreg
