#include "dual_bound.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <algorithm>

namespace certreg {

using Matrix10ld = Eigen::Matrix<long double, 10, 10>;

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

}  // namespace certreg
