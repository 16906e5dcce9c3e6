#pragma once

// The Schur complement H_kl = trace(A_k X A_l S^-1) of the HKM direction's normal equations
// H dy = r, its Cholesky factorisation (with a diagonal shift where rounding costs it its
// definiteness) and the solves with it.

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include "sdp/constraint_tables.hpp"
#include "sdp/small_dense.hpp"
#include "sdp_kernels.hpp"

namespace certreg::sdp {

template <int N>
class SchurComplement {
 public:
  using Matrix = SquareMatrix<N>;

  void resize(int n, int m) {
    B_.resize(n, n);
    H_.resize(m, m);
    factor_.resize(m, m);
    unshifted_.resize(m, m);
    reciprocal_diagonal_.resize(m);
    refinement_.resize(m);
    correction_.resize(m);
  }

  // H = (<A_k, X A_l S^-1>)_kl. H is symmetric: only k >= l is gathered.
  void form(const ConstraintTables<N>& tables, const Matrix& X, const Matrix& S_inv,
            bool use_avx2) {
    const int m = tables.count();
    for (int l = 0; l < m; ++l) {
      formSandwich(tables, l, X, S_inv, use_avx2);
      if (tables.withPaddedCount([&](auto count) { gatherPadded<count>(tables, l); })) continue;
      for (int k = l; k < m; ++k) {
        double sum = 0.0;
        for (const Term& a : tables.full(k)) sum += a.value * B_.data()[a.transposed];
        H_(k, l) = sum;
        H_(l, k) = sum;
      }
    }
  }

  // Factors H; near the optimum X approaches low rank and H loses definiteness to rounding,
  // and then H + shift max(diag H) I with the shift growing from the rounding level
  // (kFirstShift, times kShiftGrowth below kLargestShift). False when no shift gives a
  // factorisation.
  bool factor(bool use_avx2) {
    bool factored = factorOnce(use_avx2);
    shifted_ = !factored;
    if (shifted_) unshifted_ = H_;
    for (double shift = kFirstShift; !factored && shift < kLargestShift; shift *= kShiftGrowth) {
      H_.diagonal().array() += shift * H_.diagonal().maxCoeff();
      factored = factorOnce(use_avx2);
    }
    return factored;
  }

  // x = H^-1 v. The shift perturbs the Newton system, and A(dX) = rp with it: left alone, the
  // primal residual grows with every shifted step. One step of iterative refinement against the
  // unshifted H removes most of that error (of 400 random registration SDPs, 120 stalled short
  // of 1e-10 without it, 11 with it; further steps gain nothing).
  void solve(const Eigen::VectorXd& v, Eigen::VectorXd& x, bool use_avx2) {
    solveFactored(v, x, use_avx2);
    if (!shifted_) return;
    refinement_.noalias() = v - unshifted_ * x;
    solveFactored(refinement_, correction_, use_avx2);
    x += correction_;
  }

  // H's Cholesky factor L (H = L L^T) in the lower triangle; its strict upper triangle holds
  // L^T.
  const Eigen::MatrixXd& factorMatrix() const { return factor_; }

 private:
  static constexpr double kFirstShift = 1e-14;   // about the rounding of H's entries
  static constexpr double kShiftGrowth = 100.0;  // each retry's shift over the last
  static constexpr double kLargestShift = 1e-6;  // beyond it the direction is not Newton's

  // H(k, l) = <A_k, B> for k >= l over kCount padded terms each: a fixed count of products in
  // two chains, unrolled, with no bounds of its own to load per k (on the strengthened
  // relaxation, 6 terms, the gather takes 0.6 us against 0.92 us per Schur complement term by
  // term).
  template <int kCount>
  void gatherPadded(const ConstraintTables<N>& tables, int l) {
    const auto& padded = tables.padded();
    const double* b = B_.data();
    for (int k = l; k < tables.count(); ++k) {
      const std::size_t first = static_cast<std::size_t>(k) * kCount;
      const double* value = padded.values.data() + first;
      const int* transposed = padded.transposed.data() + first;
      double even = 0.0;
      double odd = 0.0;
      for (int q = 0; q < kCount; q += 2) {
        even += value[q] * b[transposed[q]];
        odd += value[q + 1] * b[transposed[q + 1]];
      }
      H_(k, l) = even + odd;
      H_(l, k) = even + odd;
    }
  }

  // B = X A_l S^-1, the sum over the nonzeros A_l(r, s) of A_l(r, s) X(:, r) S^-1(s, :), one
  // column of B at a time (a multiple of X(:, r) per nonzero). At a fixed size two columns are
  // summed at once in local vectors, which stay in registers and give two independent chains of
  // additions (4% of a solve against one column at a time); at a dynamic size one column at a
  // time in B itself, since a local vector would allocate.
  void formSandwich(const ConstraintTables<N>& tables, int l, const Matrix& X, const Matrix& S_inv,
                    bool use_avx2) {
    if constexpr (N == Eigen::Dynamic) {
      static_cast<void>(use_avx2);
      for (int j = 0; j < X.cols(); ++j) {
        B_.col(j).setZero();
        for (const Term& e : tables.full(l)) {
          B_.col(j) += (e.value * S_inv(e.col, j)) * X.col(e.row);
        }
      }
    } else {
#if CERTREG_HAVE_AVX2_KERNELS
      if (use_avx2) {
        const auto terms = tables.full(l);
        sdp_kernels::sandwichAvx2(terms.first, terms.size(), X.data(), S_inv.data(), B_.data());
        return;
      }
#endif
      static_assert(N % 2 == 0, "columns are summed in pairs");
      for (int j = 0; j < N; j += 2) {
        Vector<N> first = Vector<N>::Zero();
        Vector<N> second = Vector<N>::Zero();
        for (const Term& e : tables.full(l)) {
          const auto x = X.col(e.row);
          first += (e.value * S_inv(e.col, j)) * x;
          second += (e.value * S_inv(e.col, j + 1)) * x;
        }
        B_.col(j) = first;
        B_.col(j + 1) = second;
      }
    }
  }

  // The Cholesky factor L of H = L L^T in the lower triangle of factor_, and what
  // solveFactored needs besides: L^T in its strict upper triangle (column i holds row i of L)
  // and the reciprocals of L's diagonal. False when H is not numerically positive definite.
  bool factorOnce(bool use_avx2) {
    factor_ = H_;
    const auto m = static_cast<int>(H_.rows());
    bool factored = false;
#if CERTREG_HAVE_AVX2_KERNELS
    if (use_avx2) factored = sdp_kernels::choleskyAvx2(factor_.data(), m);
#endif
    if (!use_avx2) {
      const Eigen::LLT<Eigen::Ref<Eigen::MatrixXd>> in_place(factor_);
      factored = in_place.info() == Eigen::Success;
      for (int j = 0; factored && j < m; ++j) {
        for (int i = j + 1; i < m; ++i) factor_(j, i) = factor_(i, j);
      }
    }
    if (!factored) return false;
    reciprocal_diagonal_ = factor_.diagonal().cwiseInverse();
    return true;
  }

  // x = H^-1 v by the two triangular solves, each a column at a time: every step is one
  // multiplication and a vector update (Eigen's dynamic-size solve takes about twice as long at
  // m = 21).
  void solveFactored(const Eigen::VectorXd& v, Eigen::VectorXd& x, bool use_avx2) const {
    x = v;
    const auto m = static_cast<int>(H_.rows());
#if CERTREG_HAVE_AVX2_KERNELS
    if (use_avx2) {
      sdp_kernels::solveCholeskyAvx2(factor_.data(), reciprocal_diagonal_.data(), x.data(), m);
      return;
    }
#endif
    static_cast<void>(use_avx2);
    const Eigen::VectorXd& reciprocal = reciprocal_diagonal_;
    for (int j = 0; j < m; ++j) {  // L z = v
      x(j) *= reciprocal(j);
      x.tail(m - j - 1) -= factor_.col(j).tail(m - j - 1) * x(j);
    }
    for (int i = m - 1; i >= 0; --i) {  // L^T x = z
      x(i) *= reciprocal(i);
      x.head(i) -= factor_.col(i).head(i) * x(i);
    }
  }

  Matrix B_;           // X A_l S^-1, of the column being formed
  Eigen::MatrixXd H_;  // shifted after a shifted factorisation
  Eigen::MatrixXd factor_, unshifted_;
  Eigen::VectorXd reciprocal_diagonal_, refinement_, correction_;
  bool shifted_ = false;  // H_ holds a shifted H, unshifted_ the H formed
};

}  // namespace certreg::sdp
