#include "certreg/relaxation.hpp"

#include <Eigen/Cholesky>
#include <algorithm>

#include "form_internals.hpp"

namespace certreg {

namespace {

// Index of R(row, col) in vec(R) (column-major).
constexpr int entryIndex(int row, int col) { return 3 * col + row; }

// Adds the symmetric pair (a, b) so that r~^T A r~ gains value * r~_a * r~_b.
void addProduct(SparseSymmetricMatrix& A, int a, int b, double value) {
  if (a == b) {
    A.entries.push_back({a, a, value});
  } else {
    A.entries.push_back({std::min(a, b), std::max(a, b), 0.5 * value});
  }
}

// Columns (eq. 43): (R^T R)_jk - delta_jk y^2.
SparseSymmetricMatrix columnConstraint(int j, int k) {
  SparseSymmetricMatrix A;
  for (int i = 0; i < 3; ++i) addProduct(A, entryIndex(i, j), entryIndex(i, k), 1.0);
  if (j == k) addProduct(A, kHomogeneousIndex, kHomogeneousIndex, -1.0);
  return A;
}

// Rows (eq. 44): (R R^T)_ik - delta_ik y^2.
SparseSymmetricMatrix rowConstraint(int i, int k) {
  SparseSymmetricMatrix A;
  for (int j = 0; j < 3; ++j) addProduct(A, entryIndex(i, j), entryIndex(k, j), 1.0);
  if (i == k) addProduct(A, kHomogeneousIndex, kHomogeneousIndex, -1.0);
  return A;
}

// Handedness (eq. 45), component l of R^(i) x R^(j) - y R^(k).
SparseSymmetricMatrix handednessConstraint(int i, int j, int k, int l) {
  SparseSymmetricMatrix A;
  const int l1 = (l + 1) % 3;
  const int l2 = (l + 2) % 3;
  addProduct(A, entryIndex(l1, i), entryIndex(l2, j), 1.0);
  addProduct(A, entryIndex(l2, i), entryIndex(l1, j), -1.0);
  addProduct(A, entryIndex(l, k), kHomogeneousIndex, -1.0);
  return A;
}

}  // namespace

const char* toString(RelaxationType type) {
  return type == RelaxationType::kStrengthened ? "strengthened" : "olsson";
}

std::vector<SparseSymmetricMatrix> rotationConstraints(RelaxationType type) {
  std::vector<SparseSymmetricMatrix> constraints;
  for (int j = 0; j < 3; ++j) {
    for (int k = j; k < 3; ++k) constraints.push_back(columnConstraint(j, k));
  }
  if (type == RelaxationType::kOlsson) return constraints;
  for (int i = 0; i < 3; ++i) {
    for (int k = i; k < 3; ++k) {
      if (i == 2 && k == 2) continue;  // implied by the trace identity, see the header
      constraints.push_back(rowConstraint(i, k));
    }
  }
  for (int first = 0; first < 3; ++first) {
    for (int l = 0; l < 3; ++l) {
      constraints.push_back(handednessConstraint(first, (first + 1) % 3, (first + 2) % 3, l));
    }
  }
  return constraints;
}

std::vector<SparseSymmetricMatrix> relaxationConstraints(RelaxationType type) {
  std::vector<SparseSymmetricMatrix> constraints = rotationConstraints(type);
  SparseSymmetricMatrix homogenisation;  // eq. 46: y^2 = 1
  homogenisation.entries.push_back({kHomogeneousIndex, kHomogeneousIndex, 1.0});
  constraints.push_back(homogenisation);
  return constraints;
}

SdpProblem buildRelaxation(const Matrix10d& Q, RelaxationType type) {
  SdpProblem problem;
  problem.C = Q;
  problem.A = relaxationConstraints(type);
  const Eigen::Index m = static_cast<Eigen::Index>(problem.A.size());
  problem.b = Eigen::VectorXd::Zero(m);
  problem.b(m - 1) = 1.0;
  // Start (notes sec. 2 for its feasible half): S0 = Q + tau I > 0 (Q is PSD), from
  // multipliers -tau on the three diagonal column constraints (their sum is diag(I9, -3)) and
  // -4 tau on the homogenisation, tau = 0.03 ||Q||; X0 halfway between the strictly feasible
  // blkdiag(I9 / 3, 1), the mean of r~ r~^T over the rotations, and the centred
  // (Q + kappa I)^-1, kappa = 0.1 ||Q||, scaled to X0(9,9) = 1, so X0 >= I / 6. The centred
  // half shortens the path: on the benchmark's 32 SDPs 0.4 / 0.7 / 0.7 iterations fewer to
  // 1e-4 / 1e-6 / 1e-9 than the feasible point alone, 0.2 to 0.7 fewer on random problems from
  // sigma 0.01 to 1000. Alone, the centred point leans toward the cheapest directions of Q and
  // costs iterations on very noisy problems; the feasible half keeps X0 inside the cone. The
  // dual's smaller shift starts it nearer the optimum (whose dual objective is at least 0):
  // against tau = kappa, 0.16 / 0.19 / 0.16 iterations and 0.37 / 0.31 / 0.28 polish steps
  // fewer on the benchmark's SDPs, 0.1 iterations fewer on random problems. It leaves about one
  // random problem in 2000 (sigma 5 to 1000) without progress from this start, which the
  // solver then abandons for its own (SdpSettings::start_stall_iterations); a smaller one, more.
  const double norm_Q = Q.norm();
  const double tau = 0.03 * norm_Q + 1e-300;
  const double kappa = 0.1 * norm_Q + 1e-300;
  const Eigen::LLT<Matrix10d> shifted(Q + kappa * Matrix10d::Identity());
  if (shifted.info() != Eigen::Success) return problem;  // Q not PSD: the solver's own start
  Matrix10d centred = shifted.solve(Matrix10d::Identity());
  centred /= centred(kHomogeneousIndex, kHomogeneousIndex);
  Matrix10d feasible = Matrix10d::Identity() / 3.0;
  feasible(kHomogeneousIndex, kHomogeneousIndex) = 1.0;
  const Matrix10d X0 = 0.5 * (centred + feasible);
  problem.start_X = 0.5 * (X0 + X0.transpose());
  problem.start_y = Eigen::VectorXd::Zero(m);
  for (int j = 0, k = 0; j < 3; ++j) {
    for (int l = j; l < 3; ++l, ++k) {
      if (l == j) problem.start_y(k) = -tau;
    }
  }
  problem.start_y(m - 1) = -4.0 * tau;
  return problem;
}

}  // namespace certreg
