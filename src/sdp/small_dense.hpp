#pragma once

// Dense operations on the interior-point method's n x n matrices, at a compile-time size N
// (Eigen::Dynamic for any size): the registration SDP is 10 x 10, and fixed-size Eigen code there
// avoids the overhead that dominates dynamic-size kernels on such small matrices. Products are
// coefficient-based: at these sizes the blocked GEMM path only adds overhead. `use_avx2` selects
// the AVX2 and FMA kernels (sdp_kernels.hpp) where they exist for N.

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <cmath>
#include <limits>

#include "sdp_kernels.hpp"

namespace certreg::sdp {

using sdp_kernels::Shape;
using Term = sdp_kernels::Term;

template <int N>
using SquareMatrix = Eigen::Matrix<double, N, N>;
template <int N>
using Vector = Eigen::Matrix<double, N, 1>;

// The relative duality gap of the stopping test: |pobj - dobj| / (1 + |pobj| + |dobj|).
inline double relativeGap(double primal_objective, double dual_objective) {
  return std::abs(primal_objective - dual_objective) /
         (1.0 + std::abs(primal_objective) + std::abs(dual_objective));
}

// product = left right. At the fixed size each column of the product is summed in registers, a
// multiple of a column of `left` per term (1.6 times as fast as Eigen's lazyProduct at 10 x 10;
// the AVX2 and FMA kernel, unrolled for each shape, about 3.5 times), over the nonzeros of that
// column of `right` only when it is triangular.
template <int N, Shape shape = Shape::kFull>
void multiply(const SquareMatrix<N>& left, const SquareMatrix<N>& right, SquareMatrix<N>& product,
              bool use_avx2) {
  if constexpr (N == Eigen::Dynamic) {
    product.noalias() = left.lazyProduct(right);
  } else {
#if CERTREG_HAVE_AVX2_KERNELS
    if (use_avx2) {
      sdp_kernels::multiplyAvx2(left.data(), right.data(), product.data(), shape);
      return;
    }
#endif
    for (int j = 0; j < N; ++j) {
      const int first = shape == Shape::kLowerTriangular ? j : 0;
      const int last = shape == Shape::kUpperTriangular ? j : N - 1;
      Vector<N> sum = left.col(first) * right(first, j);
      for (int k = first + 1; k <= last; ++k) sum += left.col(k) * right(k, j);
      product.col(j) = sum;
    }
  }
}

// The Cholesky factor of a positive definite A in the lower triangle of L (its upper triangle is
// left undefined); false when A is not numerically positive definite. At 10 x 10 with AVX2 the
// kernel's, otherwise Eigen's.
template <int N>
bool factorCholesky(const SquareMatrix<N>& A, SquareMatrix<N>& L, bool use_avx2) {
  L = A;
#if CERTREG_HAVE_AVX2_KERNELS
  if constexpr (N == 10) {
    if (use_avx2) return sdp_kernels::cholesky10Avx2(L.data());
  }
#endif
  static_cast<void>(use_avx2);
  const Eigen::LLT<Eigen::Ref<SquareMatrix<N>>> in_place(L);
  return in_place.info() == Eigen::Success;
}

// U = L^-T for a lower-triangular L (U upper triangular), one column at a time: row i of L^-1 is
// (e_i - sum_{k<i} L(i, k) (row k of L^-1)) / L(i, i), a column of U. `column` is workspace of
// L's size.
template <int N>
void invertTransposedLower(const SquareMatrix<N>& L, SquareMatrix<N>& U, Vector<N>& column) {
  const auto n = static_cast<int>(L.rows());
  for (int i = 0; i < n; ++i) {
    column.setZero();
    column(i) = 1.0;
    for (int k = 0; k < i; ++k) column -= L(i, k) * U.col(k);
    U.col(i) = column * (1.0 / L(i, i));
  }
}

}  // namespace certreg::sdp
