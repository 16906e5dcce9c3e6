#pragma once

// A sparse Cholesky factorisation P A P^T = L L^T by CHOLMOD (SuiteSparse): supernodal or
// simplicial as CHOLMOD finds faster, with a
// fill-reducing ordering found once for a pattern. Internal to certreg::posegraph.

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <memory>

namespace certreg {

class SparseCholesky {
 public:
  SparseCholesky();
  ~SparseCholesky();
  SparseCholesky(const SparseCholesky&) = delete;
  SparseCholesky& operator=(const SparseCholesky&) = delete;

  /// Factors A (symmetric; its lower triangle is read). The ordering of the last pattern is
  /// reused while A's pattern stays the same. False when the factorisation meets a pivot that
  /// is not positive (A not numerically positive definite).
  bool factorize(const Eigen::SparseMatrix<double>& A);

  /// A^-1 B, after a factorisation that succeeded.
  Eigen::MatrixXd solve(const Eigen::MatrixXd& B) const;

  /// The fill-reducing order of the last factorisation (tried): row k of L is A's row
  /// permutation(k).
  Eigen::VectorXi permutation() const;

  /// The factor of the last successful factorisation: L lower triangular with
  /// (P A P^T)_kl = A_(permutation(k), permutation(l)).
  struct Factor {
    Eigen::SparseMatrix<double> L;
    Eigen::VectorXi permutation;
  };
  Factor factor() const;

 private:
  struct State;
  std::unique_ptr<State> state_;
};

}  // namespace certreg
