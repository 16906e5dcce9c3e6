#include "sdp_kernels.hpp"

#if CERTREG_HAVE_AVX2_KERNELS
#include <immintrin.h>

#include <cmath>
#include <cstddef>
#endif

namespace certreg::sdp_kernels {

#if CERTREG_HAVE_AVX2_KERNELS

bool haveAvx2() {
  static const bool available = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  return available;
}

namespace {

// A column of 10 doubles in registers: rows 0-3, 4-7 and 8-9.
struct Column {
  __m256d top;
  __m256d middle;
  __m128d bottom;
};

__attribute__((target("avx2,fma"))) inline Column zeroColumn() {
  return {_mm256_setzero_pd(), _mm256_setzero_pd(), _mm_setzero_pd()};
}

// sum += x * scalar, x a column of 10 doubles in memory.
__attribute__((target("avx2,fma"))) inline void addScaled(const double* x, double scalar,
                                                          Column& sum) {
  const __m256d s = _mm256_set1_pd(scalar);
  sum.top = _mm256_fmadd_pd(_mm256_loadu_pd(x), s, sum.top);
  sum.middle = _mm256_fmadd_pd(_mm256_loadu_pd(x + 4), s, sum.middle);
  sum.bottom = _mm_fmadd_pd(_mm_loadu_pd(x + 8), _mm256_castpd256_pd128(s), sum.bottom);
}

__attribute__((target("avx2,fma"))) inline void store(const Column& column, double* out) {
  _mm256_storeu_pd(out, column.top);
  _mm256_storeu_pd(out + 4, column.middle);
  _mm_storeu_pd(out + 8, column.bottom);
}

}  // namespace

namespace {

// The product over the nonzeros of B that `shape` allows, every loop bound a constant: fully
// unrolled, it runs in half the time of the same loops with run-time bounds.
template <Shape shape>
__attribute__((target("avx2,fma"))) inline void multiplyShaped(const double* A, const double* B,
                                                               double* C) {
#pragma GCC unroll 10
  for (int j = 0; j < 10; ++j) {
    const int first = shape == Shape::kLowerTriangular ? j : 0;
    const int last = shape == Shape::kUpperTriangular ? j : 9;
    Column sum = zeroColumn();
#pragma GCC unroll 10
    for (int k = first; k <= last; ++k) addScaled(A + 10 * k, B[10 * j + k], sum);
    store(sum, C + 10 * j);
  }
}

}  // namespace

__attribute__((target("avx2,fma"))) void multiplyAvx2(const double* A, const double* B, double* C,
                                                      Shape shape) {
  switch (shape) {
    case Shape::kFull:
      multiplyShaped<Shape::kFull>(A, B, C);
      return;
    case Shape::kUpperTriangular:
      multiplyShaped<Shape::kUpperTriangular>(A, B, C);
      return;
    case Shape::kLowerTriangular:
      multiplyShaped<Shape::kLowerTriangular>(A, B, C);
      return;
  }
}

__attribute__((target("avx2,fma"))) void gramAvx2(const double* W, int m, double* G) {
  for (int j = 0; j < 10; ++j) {
    Column sum = zeroColumn();
    for (int k = 0; k < m; ++k) addScaled(W + 10 * k, W[10 * k + j], sum);
    store(sum, G + 10 * j);
  }
}

namespace {

// Two columns at a time: two independent chains of additions, as in the portable kernel. With a
// constant count (kCount > 0) every loop is unrolled.
template <int kCount>
__attribute__((target("avx2,fma"))) inline void sandwichCounted(const Term* terms, int count,
                                                                const double* X,
                                                                const double* S_inv, double* B) {
  const int term_count = kCount > 0 ? kCount : count;
#pragma GCC unroll 5
  for (int j = 0; j < 10; j += 2) {
    Column first = zeroColumn();
    Column second = zeroColumn();
#pragma GCC unroll 8
    for (int t = 0; t < term_count; ++t) {
      const Term& term = terms[t];
      const double* x = X + 10 * term.row;
      addScaled(x, term.value * S_inv[10 * j + term.col], first);
      addScaled(x, term.value * S_inv[10 * (j + 1) + term.col], second);
    }
    store(first, B + 10 * j);
    store(second, B + 10 * (j + 1));
  }
}

}  // namespace

__attribute__((target("avx2,fma"))) void sandwichAvx2(const Term* terms, int count, const double* X,
                                                      const double* S_inv, double* B) {
  switch (count) {  // the counts of the registration relaxations' constraints
    case 1:
      sandwichCounted<1>(terms, count, X, S_inv, B);
      return;
    case 4:
      sandwichCounted<4>(terms, count, X, S_inv, B);
      return;
    case 6:
      sandwichCounted<6>(terms, count, X, S_inv, B);
      return;
    default:
      sandwichCounted<0>(terms, count, X, S_inv, B);
  }
}

namespace {

// y(0:count) -= scalar * x(0:count).
__attribute__((target("avx2,fma"))) inline void subtractScaled(const double* x, double scalar,
                                                               double* y, int count) {
  const __m256d s = _mm256_set1_pd(scalar);
  int i = 0;
  for (; i + 4 <= count; i += 4) {
    _mm256_storeu_pd(y + i, _mm256_fnmadd_pd(_mm256_loadu_pd(x + i), s, _mm256_loadu_pd(y + i)));
  }
  for (; i < count; ++i) y[i] -= scalar * x[i];
}

}  // namespace

namespace {

__attribute__((target("avx2,fma"))) inline __m128d load(const Pair& pair) {
  return _mm_loadu_pd(pair.data());
}
__attribute__((target("avx2,fma"))) inline void store(__m128d value, Pair& pair) {
  _mm_storeu_pd(pair.data(), value);
}

// tridiagonalizePairsAvx2 for n = kN > 0 (every loop bound a constant once the outer loop is
// unrolled) or any n (kN = 0).
template <int kN>
__attribute__((target("avx2,fma"))) inline void tridiagonalizePairs(Pair* a, Pair* v, Pair* w,
                                                                    int size, Pair* diagonal,
                                                                    Pair* off_diagonal) {
  const int n = kN > 0 ? kN : size;
  const __m128d zero = _mm_setzero_pd();
#pragma GCC unroll 8
  for (int k = 0; k + 2 < n; ++k) {
    const Pair* x = a + k * n;  // column k: x = A(k+1:n, k)
    __m128d sigma = zero;       // |x|^2
    for (int i = k + 1; i < n; ++i) sigma = _mm_fmadd_pd(load(x[i]), load(x[i]), sigma);
    const __m128d x0 = load(x[k + 1]);
    const __m128d root = _mm_sqrt_pd(sigma);
    const __m128d alpha = _mm_blendv_pd(root, _mm_sub_pd(zero, root), _mm_cmpgt_pd(x0, zero));
    const __m128d no_reflection = _mm_cmpeq_pd(sigma, zero);  // then beta = 0: w = 0
    const __m128d beta = _mm_blendv_pd(
        _mm_div_pd(_mm_set1_pd(1.0), _mm_fnmadd_pd(x0, alpha, sigma)), zero, no_reflection);
    for (int i = k + 1; i < n; ++i) {
      v[i] = x[i];
      store(zero, w[i]);
    }
    store(_mm_sub_pd(load(v[k + 1]), alpha), v[k + 1]);
    for (int j = k + 1; j < n; ++j) {  // w = A v, over the lower triangle
      const Pair* column = a + j * n;
      const __m128d v_j = load(v[j]);
      __m128d sum = _mm_mul_pd(load(column[j]), v_j);
      for (int i = j + 1; i < n; ++i) {
        const __m128d element = load(column[i]);
        store(_mm_fmadd_pd(element, v_j, load(w[i])), w[i]);
        sum = _mm_fmadd_pd(element, load(v[i]), sum);
      }
      store(_mm_add_pd(load(w[j]), sum), w[j]);
    }
    __m128d pv = zero;
    for (int i = k + 1; i < n; ++i) {
      const __m128d scaled = _mm_mul_pd(load(w[i]), beta);
      store(scaled, w[i]);
      pv = _mm_fmadd_pd(scaled, load(v[i]), pv);
    }
    const __m128d half_beta_pv = _mm_mul_pd(_mm_mul_pd(_mm_set1_pd(0.5), beta), pv);
    for (int i = k + 1; i < n; ++i) {
      store(_mm_fnmadd_pd(half_beta_pv, load(v[i]), load(w[i])), w[i]);
    }
    for (int j = k + 1; j < n; ++j) {  // A -= v w^T + w v^T
      Pair* column = a + j * n;
      const __m128d v_j = load(v[j]);
      const __m128d w_j = load(w[j]);
      for (int i = j; i < n; ++i) {
        const __m128d update = _mm_fmadd_pd(load(w[i]), v_j, _mm_mul_pd(load(v[i]), w_j));
        store(_mm_sub_pd(load(column[i]), update), column[i]);
      }
    }
    store(_mm_blendv_pd(alpha, zero, no_reflection), off_diagonal[k]);
  }
  for (int i = 0; i < n; ++i) diagonal[i] = a[i * n + i];
  if (n >= 2) off_diagonal[n - 2] = a[(n - 2) * n + n - 1];
}

}  // namespace

__attribute__((target("avx2,fma"))) void tridiagonalizePairsAvx2(Pair* a, Pair* v, Pair* w, int n,
                                                                 Pair* diagonal,
                                                                 Pair* off_diagonal) {
  if (n == 10) {
    tridiagonalizePairs<10>(a, v, w, n, diagonal, off_diagonal);
  } else {
    tridiagonalizePairs<0>(a, v, w, n, diagonal, off_diagonal);
  }
}

__attribute__((target("avx2,fma"))) bool choleskyAvx2(double* H, int m) {
  for (int j = 0; j < m; ++j) {
    double* column = H + static_cast<std::ptrdiff_t>(j) * m;
    // H(j:m, j) -= L(j:m, 0:j) L(j, 0:j)^T, four rows at a time in a register.
    int i = j;
    for (; i + 4 <= m; i += 4) {
      __m256d sum = _mm256_loadu_pd(column + i);
      for (int k = 0; k < j; ++k) {
        const double* factor = H + static_cast<std::ptrdiff_t>(k) * m;
        sum = _mm256_fnmadd_pd(_mm256_loadu_pd(factor + i), _mm256_set1_pd(factor[j]), sum);
      }
      _mm256_storeu_pd(column + i, sum);
    }
    for (; i < m; ++i) {
      double sum = column[i];
      for (int k = 0; k < j; ++k) {
        const double* factor = H + static_cast<std::ptrdiff_t>(k) * m;
        sum -= factor[i] * factor[j];
      }
      column[i] = sum;
    }
    if (!(column[j] > 0.0)) return false;
    const double pivot = std::sqrt(column[j]);
    column[j] = pivot;
    const double reciprocal = 1.0 / pivot;
    for (i = j + 1; i < m; ++i) {
      column[i] *= reciprocal;
      H[static_cast<std::ptrdiff_t>(i) * m + j] = column[i];  // L^T(j, i), read by no later column
    }
  }
  return true;
}

// Column j holds, below its diagonal, the Schur complement's column after j pivots; updating the
// rows above the diagonal too (the strict upper triangle) keeps every update a full register.
__attribute__((target("avx2,fma"))) bool cholesky10Avx2(double* A) {
  double reciprocal[10];
  for (int j = 0; j < 10; ++j) {
    const double* column = A + 10 * j;
    const double pivot = column[j];
    if (!(pivot > 0.0)) return false;
    reciprocal[j] = 1.0 / pivot;
    const __m256d head = _mm256_loadu_pd(column);
    const __m256d middle = _mm256_loadu_pd(column + 4);
    const __m128d tail = _mm_loadu_pd(column + 8);
    for (int c = j + 1; c < 10; ++c) {  // A(:, c) -= (A(c, j) / d_j) A(:, j)
      double* target = A + 10 * c;
      const double factor = -column[c] * reciprocal[j];
      if (c < 4) {
        _mm256_storeu_pd(target,
                         _mm256_fmadd_pd(_mm256_set1_pd(factor), head, _mm256_loadu_pd(target)));
      }
      if (c < 8) {
        _mm256_storeu_pd(target + 4, _mm256_fmadd_pd(_mm256_set1_pd(factor), middle,
                                                     _mm256_loadu_pd(target + 4)));
      }
      _mm_storeu_pd(target + 8, _mm_fmadd_pd(_mm_set1_pd(factor), tail, _mm_loadu_pd(target + 8)));
    }
  }
  for (int j = 0; j < 10; ++j) {  // L(j:, j) = A(j:, j) / sqrt(d_j), d_j = A(j, j)
    double* column = A + 10 * j;
    const double scale = std::sqrt(reciprocal[j]);
    for (int i = j; i < 10; ++i) column[i] *= scale;
  }
  return true;
}

__attribute__((target("avx2,fma"))) void solveCholeskyAvx2(const double* factors,
                                                           const double* reciprocal, double* x,
                                                           int m) {
  for (int j = 0; j < m; ++j) {  // L z = x: L(j+1:m, j) below the diagonal
    x[j] *= reciprocal[j];
    subtractScaled(factors + static_cast<std::ptrdiff_t>(j) * m + j + 1, x[j], x + j + 1,
                   m - j - 1);
  }
  for (int i = m - 1; i >= 0; --i) {  // L^T x = z: L^T(0:i, i) above it
    x[i] *= reciprocal[i];
    subtractScaled(factors + static_cast<std::ptrdiff_t>(i) * m, x[i], x, i);
  }
}

#else

bool haveAvx2() { return false; }

#endif

}  // namespace certreg::sdp_kernels
