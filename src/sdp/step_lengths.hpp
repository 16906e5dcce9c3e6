#pragma once

// The primal and the dual step lengths: how far X + alpha dX and S + alpha dS stay in the cone,
// from a proved lower bound on the smallest eigenvalue of L^-1 D L^-T.

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <limits>
#include <type_traits>
#include <vector>

#include "sdp/small_dense.hpp"
#include "sdp_kernels.hpp"

namespace certreg::sdp {

template <int N>
class StepLengths {
 public:
  using Matrix = SquareMatrix<N>;

  void resize(int n) {
    n_ = n;
    for (Matrix* M : {&T1_, &T2_, &reduced_}) M->resize(n, n);
    for (Vector<N>* v : {&diagonals_[0], &diagonals_[1], &off_diagonals_[0], &off_diagonals_[1]}) {
      v->resize(n);
    }
    if constexpr (N == Eigen::Dynamic) {
      lanes_.resize(static_cast<std::size_t>(n) * static_cast<std::size_t>(n));
      householder_.resize(static_cast<std::size_t>(n));
      work_.resize(static_cast<std::size_t>(n));
    }
  }

  // The primal and the dual step, {alpha_p, alpha_d}: min(1, fraction * alpha_max), alpha_max
  // the largest alpha with L L^T + alpha D PSD for (L, D) = (L_X, dX) and (L_S, dS), given
  // U = L^-T: alpha_max = -1 / lambda_min(U^T D U), with lambda_min bounded from below so that a
  // step never overshoots the boundary of the cone.
  std::array<double, 2> compute(const Matrix& U_X, const Matrix& dX, const Matrix& U_S,
                                const Matrix& dS, double fraction, bool use_avx2) {
    reduce(U_X, dX, 0, use_avx2);
    reduce(U_S, dS, 1, use_avx2);
    tridiagonalize(use_avx2);
    std::array<double, 2> alpha;
    for (int lane = 0; lane < 2; ++lane) {
      const double smallest = smallestEigenvalueLowerBound(lane, -fraction);
      alpha[lane] = smallest >= -fraction ? 1.0 : -fraction / smallest;
    }
    return alpha;
  }

 private:
  // Laguerre's iteration (smallestEigenvalueLowerBound): its start below the Gershgorin bound,
  // by kStartMargin relative and kStartOffset absolute; at most kMaxIterations; it stops when a
  // step gains less than kRelativeGain of the iterate (the step length needs no more).
  static constexpr double kStartMargin = 1e-12;
  static constexpr double kStartOffset = 1e-300;
  static constexpr int kMaxIterations = 64;
  static constexpr double kRelativeGain = 1e-3;

  // The lower triangle of U^T D U = (D U)^T U into lane `lane` of the tridiagonalisation's
  // input: both products have the triangular U as their right factor.
  void reduce(const Matrix& U, const Matrix& D, int lane, bool use_avx2) {
    multiply<N, Shape::kUpperTriangular>(D, U, T1_, use_avx2);
    T2_ = T1_.transpose();
    multiply<N, Shape::kUpperTriangular>(T2_, U, reduced_, use_avx2);
    for (int j = 0; j < n_; ++j) {
      for (int i = j; i < n_; ++i) lanes_[j * n_ + i][lane] = reduced_(i, j);
    }
  }

  // A lower bound on lambda_min of the tridiagonal matrix in lane `lane`, or `floor` when
  // lambda_min >= floor. Laguerre's iteration on det(T - x I) from the Gershgorin bound: from the
  // left of the spectrum it rises monotonically to lambda_min (all roots are real), cubically
  // for a simple root, exactly for a multiple one. Every iterate is checked by the Sturm count to
  // lie below lambda_min(T), so rounding in the iteration never yields an overshoot (T is
  // U^T D U to the reduction's rounding, which the step fraction absorbs).
  double smallestEigenvalueLowerBound(int lane, double floor) const {
    const Vector<N>& diagonal = diagonals_[lane];
    const Vector<N>& off_diagonal = off_diagonals_[lane];
    const int n = n_;
    double lower = std::numeric_limits<double>::infinity();
    for (int k = 0; k < n; ++k) {
      const double radius = (k > 0 ? std::abs(off_diagonal(k - 1)) : 0.0) +
                            (k + 1 < n ? std::abs(off_diagonal(k)) : 0.0);
      lower = std::min(lower, diagonal(k) - radius);
    }
    if (sturm(diagonal, off_diagonal, floor).below) return floor;
    // Step back from the Gershgorin bound so that T - x I is safely positive definite.
    double x = lower - kStartMargin * (std::abs(lower) + std::abs(floor)) - kStartOffset;
    for (int iteration = 0; iteration < kMaxIterations; ++iteration) {
      const SturmValues values = sturm(diagonal, off_diagonal, x);
      if (!values.below) break;  // rounding; the last verified x stands
      lower = x;
      const double spread = std::max(0.0, (n - 1) * (n * values.H - values.G * values.G));
      const double step = n / (values.G + std::sqrt(spread));
      if (!(step > kRelativeGain * std::abs(x))) break;
      x += step;
    }
    return lower;
  }

  // Reduces both lanes' symmetric matrices A (lower triangles, column-major) to tridiagonal form
  // (diagonals_, off_diagonals_) by Householder reflections H A H, H = I - beta v v^T with v zero
  // above row k + 1: with p = beta A v and w = p - (beta/2)(p^T v) v, H A H = A - v w^T - w v^T.
  // The two reductions run in lockstep, every operation on a pair of lanes, which the compiler
  // turns into one vector instruction (in isolation 3.4 times as fast as the two one after the
  // other, 4% of a solve) with the same rounding.
  void tridiagonalize(bool use_avx2) {
#if CERTREG_HAVE_AVX2_KERNELS
    if constexpr (N != Eigen::Dynamic) {
      if (use_avx2) {
        sdp_kernels::tridiagonalizePairsAvx2(lanes_.data(), householder_.data(), work_.data(), N,
                                             diagonal_pairs_.data(), off_diagonal_pairs_.data());
        for (int p = 0; p < 2; ++p) {
          for (int i = 0; i < N; ++i) diagonals_[p](i) = diagonal_pairs_[i][p];
          for (int i = 0; i + 1 < N; ++i) off_diagonals_[p](i) = off_diagonal_pairs_[i][p];
        }
        return;
      }
    }
#endif
    static_cast<void>(use_avx2);
    const int n = N == Eigen::Dynamic ? n_ : N;
    Lanes* a = lanes_.data();
    Lanes* v = householder_.data();
    Lanes* w = work_.data();
    for (int k = 0; k + 2 < n; ++k) {
      Lanes sigma{0.0, 0.0};  // |x|^2, x = A(k+1:n, k)
      for (int i = k + 1; i < n; ++i) {
        for (int p = 0; p < 2; ++p) sigma[p] += a[k * n + i][p] * a[k * n + i][p];
      }
      Lanes alpha;
      Lanes beta;  // 2 / |v|^2, or 0 when x = 0: no reflection (w = 0)
      for (int p = 0; p < 2; ++p) {
        const double x0 = a[k * n + k + 1][p];
        const double root = std::sqrt(sigma[p]);
        alpha[p] = x0 > 0.0 ? -root : root;
        beta[p] = sigma[p] == 0.0 ? 0.0 : 1.0 / (sigma[p] - x0 * alpha[p]);
      }
      for (int i = k + 1; i < n; ++i) {
        for (int p = 0; p < 2; ++p) {
          v[i][p] = a[k * n + i][p];
          w[i][p] = 0.0;
        }
      }
      for (int p = 0; p < 2; ++p) v[k + 1][p] -= alpha[p];
      for (int j = k + 1; j < n; ++j) {
        Lanes sum;
        for (int p = 0; p < 2; ++p) sum[p] = a[j * n + j][p] * v[j][p];
        for (int i = j + 1; i < n; ++i) {
          for (int p = 0; p < 2; ++p) {
            w[i][p] += a[j * n + i][p] * v[j][p];
            sum[p] += a[j * n + i][p] * v[i][p];
          }
        }
        for (int p = 0; p < 2; ++p) w[j][p] += sum[p];
      }
      Lanes pv{0.0, 0.0};
      for (int i = k + 1; i < n; ++i) {
        for (int p = 0; p < 2; ++p) {
          w[i][p] *= beta[p];
          pv[p] += w[i][p] * v[i][p];
        }
      }
      for (int i = k + 1; i < n; ++i) {
        for (int p = 0; p < 2; ++p) w[i][p] -= 0.5 * beta[p] * pv[p] * v[i][p];
      }
      for (int j = k + 1; j < n; ++j) {
        for (int i = j; i < n; ++i) {
          for (int p = 0; p < 2; ++p) a[j * n + i][p] -= v[i][p] * w[j][p] + w[i][p] * v[j][p];
        }
      }
      for (int p = 0; p < 2; ++p) off_diagonals_[p](k) = sigma[p] == 0.0 ? 0.0 : alpha[p];
    }
    for (int p = 0; p < 2; ++p) {
      for (int i = 0; i < n; ++i) diagonals_[p](i) = a[i * n + i][p];
      if (n >= 2) off_diagonals_[p](n - 2) = a[(n - 2) * n + n - 1][p];
    }
  }

  // The pivots q_k of the LDL^T factorisation of T - x I (the Sturm sequence) and their
  // derivatives in x give, with f(x) = det(T - x I) = prod q_k, G = -f'/f = sum 1/(lambda_i - x)
  // and H = -(f'/f)' = sum 1/(lambda_i - x)^2. `below` is x < lambda_min: every q_k positive.
  struct SturmValues {
    bool below;
    double G;
    double H;
  };
  static SturmValues sturm(const Vector<N>& diagonal, const Vector<N>& off_diagonal, double x) {
    const int n = static_cast<int>(diagonal.size());
    double q = diagonal(0) - x;
    double dq = -1.0;
    double ddq = 0.0;
    bool below = q > 0.0;
    double g_sum = -dq / q;
    double h_sum = g_sum * g_sum;
    for (int k = 1; k < n && below; ++k) {
      const double inverse = 1.0 / q;
      const double r = off_diagonal(k - 1) * off_diagonal(k - 1) * inverse;
      const double ratio = dq * inverse;
      const double next_ddq = r * (ddq * inverse - 2.0 * ratio * ratio);
      dq = -1.0 + r * ratio;
      ddq = next_ddq;
      q = diagonal(k) - x - r;
      below = q > 0.0;
      const double g = dq / q;
      g_sum -= g;
      h_sum -= ddq / q - g * g;
    }
    return {below, g_sum, h_sum};
  }

  using Lanes = std::array<double, 2>;  // the primal and the dual step's reductions
  // n (or n * n) lanes: in place at a fixed size, allocated once (resize) at a dynamic one.
  static constexpr std::size_t kSize = N == Eigen::Dynamic ? 1 : static_cast<std::size_t>(N);
  template <std::size_t kCount>
  using LaneStorage =
      std::conditional_t<N == Eigen::Dynamic, std::vector<Lanes>, std::array<Lanes, kCount>>;

  int n_ = 0;
  Matrix T1_, T2_, reduced_;
  LaneStorage<kSize * kSize> lanes_;
  LaneStorage<kSize> householder_, work_;
  LaneStorage<kSize> diagonal_pairs_, off_diagonal_pairs_;  // the AVX2 kernel's T
  std::array<Vector<N>, 2> diagonals_, off_diagonals_;
};

}  // namespace certreg::sdp
