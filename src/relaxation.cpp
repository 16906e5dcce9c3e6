#include "certreg/relaxation.hpp"

#include <algorithm>

namespace certreg {

namespace {

constexpr int kHomogeneous = 9;  // index of y in r~ = [vec(R); y]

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
  if (j == k) addProduct(A, kHomogeneous, kHomogeneous, -1.0);
  return A;
}

// Rows (eq. 44): (R R^T)_ik - delta_ik y^2.
SparseSymmetricMatrix rowConstraint(int i, int k) {
  SparseSymmetricMatrix A;
  for (int j = 0; j < 3; ++j) addProduct(A, entryIndex(i, j), entryIndex(k, j), 1.0);
  if (i == k) addProduct(A, kHomogeneous, kHomogeneous, -1.0);
  return A;
}

// Handedness (eq. 45), component l of R^(i) x R^(j) - y R^(k).
SparseSymmetricMatrix handednessConstraint(int i, int j, int k, int l) {
  SparseSymmetricMatrix A;
  const int l1 = (l + 1) % 3;
  const int l2 = (l + 2) % 3;
  addProduct(A, entryIndex(l1, i), entryIndex(l2, j), 1.0);
  addProduct(A, entryIndex(l2, i), entryIndex(l1, j), -1.0);
  addProduct(A, entryIndex(l, k), kHomogeneous, -1.0);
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

SdpProblem buildRelaxation(const Matrix10d& Q, RelaxationType type) {
  SdpProblem problem;
  problem.C = Q;
  problem.A = rotationConstraints(type);
  SparseSymmetricMatrix homogenisation;  // eq. 46: y^2 = 1
  homogenisation.entries.push_back({kHomogeneous, kHomogeneous, 1.0});
  problem.A.push_back(homogenisation);
  const Eigen::Index m = static_cast<Eigen::Index>(problem.A.size());
  problem.b = Eigen::VectorXd::Zero(m);
  problem.b(m - 1) = 1.0;
  // Strictly feasible start (notes sec. 2): X = blkdiag(I9 / 3, 1), the mean of r~ r~^T over
  // the rotations, and S = Q + tau I > 0 (Q is PSD): multipliers -tau on the three diagonal
  // column constraints (their sum is diag(I9, -3)) and -4 tau on the homogenisation.
  const double tau = 0.1 * Q.norm() + 1e-300;
  problem.start_X = Eigen::MatrixXd::Identity(10, 10) / 3.0;
  problem.start_X(kHomogeneous, kHomogeneous) = 1.0;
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
