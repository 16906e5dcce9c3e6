#include "certreg/sdp_solver.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <type_traits>
#include <vector>

#include "sdp_kernels.hpp"

namespace certreg {

double SparseSymmetricMatrix::dot(const Eigen::MatrixXd& X) const {
  double sum = 0.0;
  for (const Entry& e : entries) {
    sum += e.row == e.col ? e.value * X(e.row, e.row) : 2.0 * e.value * X(e.row, e.col);
  }
  return sum;
}

void SparseSymmetricMatrix::addTo(Eigen::MatrixXd& Y, double alpha) const {
  for (const Entry& e : entries) {
    Y(e.row, e.col) += alpha * e.value;
    if (e.row != e.col) Y(e.col, e.row) += alpha * e.value;
  }
}

Eigen::MatrixXd SparseSymmetricMatrix::toDense(int n) const {
  Eigen::MatrixXd Y = Eigen::MatrixXd::Zero(n, n);
  addTo(Y, 1.0);
  return Y;
}

const char* toString(SdpStatus status) {
  switch (status) {
    case SdpStatus::kOptimal:
      return "optimal";
    case SdpStatus::kIterationLimit:
      return "iteration_limit";
    case SdpStatus::kStalled:
      return "stalled";
    case SdpStatus::kNumericalFailure:
      return "numerical_failure";
    case SdpStatus::kPrimalInfeasible:
      return "primal_infeasible";
    case SdpStatus::kDualInfeasible:
      return "dual_infeasible";
    case SdpStatus::kInvalidProblem:
      return "invalid_problem";
  }
  return "unknown";
}

namespace {

// The relative duality gap of the stopping test: |pobj - dobj| / (1 + |pobj| + |dobj|).
double relativeGap(double primal_objective, double dual_objective) {
  return std::abs(primal_objective - dual_objective) /
         (1.0 + std::abs(primal_objective) + std::abs(dual_objective));
}

using FullEntry = sdp_kernels::Term;
using sdp_kernels::Shape;

// Iterates of the interior-point method for matrices of compile-time size N (Eigen::Dynamic
// for any size): the registration SDP is 10 x 10, and fixed-size Eigen code there avoids the
// overhead that dominates dynamic-size kernels on such small matrices. Products are
// coefficient-based: at these sizes the blocked GEMM path only adds overhead.
template <int N>
struct Iterates {
  using Matrix = Eigen::Matrix<double, N, N>;
  using Vector = Eigen::Matrix<double, N, 1>;

  void resize(int n, int m) {
    if (n == n_ && m == m_) return;
    n_ = n;
    m_ = m;
    for (Matrix* M :
         {&X,      &S,      &S_inv, &U_X, &U_S,     &Rd,     &G,      &K,        &B,   &dX, &dS,
          &dX_aff, &dS_aff, &T1,    &T2,  &reduced, &best_X, &best_S, &polish_X, &L_X, &L_S}) {
      M->resize(n, n);
    }
    for (Eigen::VectorXd* v :
         {&y, &dy, &rp, &base, &A_S_inv, &rhs, &Av, &refinement, &correction, &best_y, &polish_y}) {
      v->resize(m);
    }
    for (Vector* v :
         {&diagonals[0], &diagonals[1], &off_diagonals[0], &off_diagonals[1], &column}) {
      v->resize(n);
    }
    if constexpr (N == Eigen::Dynamic) {
      lanes.resize(static_cast<std::size_t>(n) * static_cast<std::size_t>(n));
      householder.resize(static_cast<std::size_t>(n));
      work.resize(static_cast<std::size_t>(n));
    }
    for (Matrix* M :
         {&polish.Z, &polish.residual, &polish.L, &polish.hessian, &polish.U, &polish.factor}) {
      M->resize(n, n);
    }
    for (Vector* v :
         {&polish.v, &polish.Zv, &polish.dv, &polish.trial, &polish.work, &polish.coefficients}) {
      v->resize(n);
    }
    for (Eigen::VectorXd* v : {&polish.y, &polish.F, &polish.y_work}) v->resize(m);
    polish.W.resize(n, m);
    polish.scaled_Wt.resize(m, n);
    polish.pivots.resize(static_cast<std::size_t>(n));
    polish.is_pivot.resize(static_cast<std::size_t>(n));
    schur.resize(m, m);
    schur_factor.resize(m, m);
    unshifted_schur.resize(m, m);
    schur_reciprocal_diagonal.resize(m);
  }

  // An element (i, j), i >= j, of the adjoint that one A_k alone has: offsets `index` of (i, j)
  // and `mirror` of (j, i), that k and its value there.
  struct AdjointTerm {
    int index;
    int mirror;
    int constraint;
    double value;
  };
  // An element that several A_k have: their k and values in adjoint_constraints,
  // adjoint_values[first, last).
  struct AdjointElement {
    int index;
    int mirror;
    int first;
    int last;
  };

  // The tables of the A_k's terms; kept when A is the last solve's (the registration solves its
  // relaxation's constraints again and again, and comparing them costs less than building).
  void setConstraints(const std::vector<SparseSymmetricMatrix>& A) {
    if (sameConstraints(A)) return;
    constraints_n = n_;
    constraint_entries.clear();
    constraint_sizes.clear();
    for (const SparseSymmetricMatrix& A_k : A) {
      constraint_sizes.push_back(A_k.entries.size());
      constraint_entries.insert(constraint_entries.end(), A_k.entries.begin(), A_k.entries.end());
    }
    std::size_t count = 0;  // exactly the terms below: `terms` holds no other constraints'
    for (const SparseSymmetricMatrix& A_k : A) {
      for (const SparseSymmetricMatrix::Entry& e : A_k.entries) count += e.row == e.col ? 1 : 2;
    }
    terms.resize(count);
    term_offsets.resize(A.size() + 1);
    FullEntry* next = terms.data();
    for (std::size_t k = 0; k < A.size(); ++k) {
      term_offsets[k] = static_cast<int>(next - terms.data());
      for (const SparseSymmetricMatrix::Entry& e : A[k].entries) {
        *next++ = {e.row, e.col, e.value, e.row * n_ + e.col};
        if (e.row != e.col) *next++ = {e.col, e.row, e.value, e.col * n_ + e.row};
      }
    }
    term_offsets[A.size()] = static_cast<int>(next - terms.data());
    buildAdjointTables();
    // Every A_k's terms padded with zeros to the same even count, when that is small.
    int most = 0;
    for (std::size_t k = 0; k < A.size(); ++k) {
      most = std::max(most, term_offsets[k + 1] - term_offsets[k]);
    }
    padded_count = most <= kMostPaddedTerms ? (most + 1) / 2 * 2 : 0;
    padded_values.assign(A.size() * static_cast<std::size_t>(padded_count), 0.0);
    padded_transposed.assign(padded_values.size(), 0);
    padded_rows.assign(padded_values.size(), 0);
    padded_cols.assign(padded_values.size(), 0);
    for (std::size_t k = 0; k < A.size() && padded_count > 0; ++k) {
      std::size_t slot = k * static_cast<std::size_t>(padded_count);
      for (const FullEntry& e : full(static_cast<int>(k))) {
        padded_values[slot] = e.value;
        padded_transposed[slot] = e.transposed;
        padded_rows[slot] = e.row;
        padded_cols[slot++] = e.col;
      }
    }
  }

  // The adjoint's terms by element of the lower triangle, in the order of `terms`: a counting
  // sort of the terms with row >= col on their element, one pass over the terms.
  void buildAdjointTables() {
    const std::size_t elements = static_cast<std::size_t>(n_) * static_cast<std::size_t>(n_);
    std::vector<int> element_first(elements + 1, 0);     // by offset j * n + i of (i, j)
    const auto offset_of = [this](const FullEntry& e) {  // of (e.row, e.col)
      return static_cast<std::size_t>(e.col) * static_cast<std::size_t>(n_) +
             static_cast<std::size_t>(e.row);
    };
    for (const FullEntry& e : terms) {
      if (e.row >= e.col) ++element_first[offset_of(e) + 1];
    }
    for (std::size_t offset = 0; offset < elements; ++offset) {
      element_first[offset + 1] += element_first[offset];
    }
    std::vector<int> next(element_first.begin(), element_first.end() - 1);
    std::vector<int> constraint(static_cast<std::size_t>(element_first[elements]));
    std::vector<double> value(constraint.size());
    const int constraint_count = static_cast<int>(term_offsets.size()) - 1;
    for (int k = 0; k < constraint_count; ++k) {
      for (const FullEntry& e : full(k)) {
        if (e.row < e.col) continue;
        const auto slot = static_cast<std::size_t>(next[offset_of(e)]++);
        constraint[slot] = k;
        value[slot] = e.value;
      }
    }
    adjoint_terms.clear();
    adjoint_elements.clear();
    adjoint_constraints.clear();
    adjoint_values.clear();
    adjoint_uncovered.clear();
    for (int j = 0; j < n_; ++j) {
      for (int i = j; i < n_; ++i) {
        const int index = j * n_ + i;
        const int mirror = i * n_ + j;
        const int begin = element_first[static_cast<std::size_t>(index)];
        const int end = element_first[static_cast<std::size_t>(index) + 1];
        if (end == begin) {
          adjoint_uncovered.push_back(index);
          if (mirror != index) adjoint_uncovered.push_back(mirror);
        } else if (end == begin + 1) {
          const auto only = static_cast<std::size_t>(begin);
          adjoint_terms.push_back({index, mirror, constraint[only], value[only]});
        } else {
          const int first = static_cast<int>(adjoint_values.size());
          adjoint_constraints.insert(adjoint_constraints.end(), constraint.begin() + begin,
                                     constraint.begin() + end);
          adjoint_values.insert(adjoint_values.end(), value.begin() + begin, value.begin() + end);
          adjoint_elements.push_back({index, mirror, first, first + (end - begin)});
        }
      }
    }
    // By their count of terms, so that the loop over an element's terms runs the same count
    // many times in a row, which the branch predictor follows.
    std::stable_sort(adjoint_elements.begin(), adjoint_elements.end(),
                     [](const AdjointElement& a, const AdjointElement& b) {
                       return a.last - a.first < b.last - b.first;
                     });
  }

  bool sameConstraints(const std::vector<SparseSymmetricMatrix>& A) const {
    if (constraints_n != n_ || A.size() != constraint_sizes.size()) return false;
    const SparseSymmetricMatrix::Entry* cached = constraint_entries.data();
    for (std::size_t k = 0; k < A.size(); ++k) {
      if (A[k].entries.size() != constraint_sizes[k]) return false;
      for (const SparseSymmetricMatrix::Entry& e : A[k].entries) {
        // The same value and sign: a cached table must give the same arithmetic (-0.0 == 0.0).
        if (e.row != cached->row || e.col != cached->col || !(e.value == cached->value) ||
            std::signbit(e.value) != std::signbit(cached->value)) {
          return false;
        }
        ++cached;
      }
    }
    return true;
  }

  // The nonzeros of A_k, both triangles.
  struct TermRange {
    const FullEntry* first;
    const FullEntry* last;
    const FullEntry* begin() const { return first; }
    const FullEntry* end() const { return last; }
    int size() const { return static_cast<int>(last - first); }
  };
  TermRange full(int k) const {
    return {terms.data() + term_offsets[static_cast<std::size_t>(k)],
            terms.data() + term_offsets[static_cast<std::size_t>(k) + 1]};
  }

  // product = left right. At the fixed size each column of the product is summed in
  // registers, a multiple of a column of `left` per term (1.6 times as fast as Eigen's
  // lazyProduct at 10 x 10; the AVX2 and FMA kernel, unrolled for each shape, about 3.5 times),
  // over the nonzeros of that column of `right` only when it is triangular.
  template <Shape shape = Shape::kFull>
  void multiply(const Matrix& left, const Matrix& right, Matrix& product) const {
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
        Vector sum = left.col(first) * right(first, j);
        for (int k = first + 1; k <= last; ++k) sum += left.col(k) * right(k, j);
        product.col(j) = sum;
      }
    }
  }

  // out_k = <A_k, M> = trace(A_k M), for any square M.
  void applyA(const Matrix& M, Eigen::VectorXd& out) const {
    const bool padded = withPaddedCount([&](auto count) { applyPadded<count>(M, out); });
    if (padded) return;
    for (int k = 0; k < m_; ++k) {
      double sum = 0.0;
      for (const FullEntry& e : full(k)) sum += e.value * M.data()[e.transposed];
      out(k) = sum;
    }
  }

  // applyA over kCount padded terms each, in one chain as term by term: a padding term adds
  // 0 * M(0, 0), which leaves a sum from 0.0 unchanged for a finite M (such a sum is never -0).
  template <int kCount>
  void applyPadded(const Matrix& M, Eigen::VectorXd& out) const {
    const double* m = M.data();
    for (int k = 0; k < m_; ++k) {
      const std::size_t first = static_cast<std::size_t>(k) * kCount;
      const double* value = padded_values.data() + first;
      const int* transposed = padded_transposed.data() + first;
      double sum = 0.0;
      for (int q = 0; q < kCount; ++q) sum += value[q] * m[transposed[q]];
      out(k) = sum;
    }
  }

  // Calls f(std::integral_constant<int, padded_count>) and is true when the terms are padded
  // (padded_count > 0), for the kernels unrolled to each count.
  template <class F>
  bool withPaddedCount(F f) const {
    switch (padded_count) {
      case 2:
        f(std::integral_constant<int, 2>{});
        return true;
      case 4:
        f(std::integral_constant<int, 4>{});
        return true;
      case 6:
        f(std::integral_constant<int, 6>{});
        return true;
      case 8:
        f(std::integral_constant<int, 8>{});
        return true;
      default:
        return false;
    }
  }

  // Y = sum_k v_k A_k.
  void applyAdjoint(const Eigen::VectorXd& v, Matrix& Y) const {
    for (const int index : adjoint_uncovered) Y.data()[index] = 0.0;
    forEachAdjointElement(v, [&](int index, int mirror, double sum) {
      Y.data()[index] = sum;
      Y.data()[mirror] = sum;
    });
  }

  // Z = C - sum_k v_k A_k, the dual matrix of multipliers v.
  void formDual(const Matrix& C, const Eigen::VectorXd& v, Matrix& Z) const {
    for (const int index : adjoint_uncovered) Z.data()[index] = C.data()[index];
    forEachAdjointElement(v, [&](int index, int mirror, double sum) {
      Z.data()[index] = C.data()[index] - sum;
      Z.data()[mirror] = C.data()[mirror] - sum;
    });
  }

  // store(index, mirror, (sum_k v_k A_k)(i, j)) for each element (i, j), i >= j, that some A_k
  // has, summed from 0.0 over its terms in the order of `terms` (as adding term by term into a
  // zeroed Y, without waiting on the store of a previous term to the same element). (i, j) and
  // (j, i) have the same terms in the same order, so one sum serves both.
  template <class Store>
  void forEachAdjointElement(const Eigen::VectorXd& v, Store store) const {
    for (const AdjointTerm& term : adjoint_terms) {
      store(term.index, term.mirror, 0.0 + v(term.constraint) * term.value);  // never -0
    }
    for (const AdjointElement& element : adjoint_elements) {
      double sum = 0.0;
      for (int q = element.first; q < element.last; ++q) {
        sum += v(adjoint_constraints[static_cast<std::size_t>(q)]) *
               adjoint_values[static_cast<std::size_t>(q)];
      }
      store(element.index, element.mirror, sum);
    }
  }

  // H_kl = trace(A_k X A_l S^-1) = <A_k, B_l> with B_l = X A_l S^-1. H is symmetric: only
  // k >= l is gathered.
  void formSchurComplement() {
    for (int l = 0; l < m_; ++l) {
      formSandwich(l);
      if (withPaddedCount([&](auto count) { gatherPadded<count>(l); })) continue;
      for (int k = l; k < m_; ++k) {
        double sum = 0.0;
        for (const FullEntry& a : full(k)) sum += a.value * B.data()[a.transposed];
        schur(k, l) = sum;
        schur(l, k) = sum;
      }
    }
  }

  // H(k, l) = <A_k, B> for k >= l over kCount padded terms each: a fixed count of products in
  // two chains, unrolled, with no bounds of its own to load per k (on the strengthened
  // relaxation, 6 terms, the gather takes 0.6 us against 0.92 us per Schur complement term by
  // term).
  template <int kCount>
  void gatherPadded(int l) {
    const double* b = B.data();
    for (int k = l; k < m_; ++k) {
      const std::size_t first = static_cast<std::size_t>(k) * kCount;
      const double* value = padded_values.data() + first;
      const int* transposed = padded_transposed.data() + first;
      double even = 0.0;
      double odd = 0.0;
      for (int q = 0; q < kCount; q += 2) {
        even += value[q] * b[transposed[q]];
        odd += value[q + 1] * b[transposed[q + 1]];
      }
      schur(k, l) = even + odd;
      schur(l, k) = even + odd;
    }
  }

  // B = X A_l S^-1, the sum over the nonzeros A_l(r, s) of A_l(r, s) X(:, r) S^-1(s, :), one
  // column of B at a time (a multiple of X(:, r) per nonzero). At a fixed size two columns are
  // summed at once in local vectors, which stay in registers and give two independent chains of
  // additions (4% of a solve against one column at a time); at a dynamic size one column at a
  // time in B itself, since a local vector would allocate.
  void formSandwich(int l) {
    if constexpr (N == Eigen::Dynamic) {
      for (int j = 0; j < n_; ++j) {
        B.col(j).setZero();
        for (const FullEntry& e : full(l)) B.col(j) += (e.value * S_inv(e.col, j)) * X.col(e.row);
      }
    } else {
#if CERTREG_HAVE_AVX2_KERNELS
      if (use_avx2) {
        sdp_kernels::sandwichAvx2(full(l).first, full(l).size(), X.data(), S_inv.data(), B.data());
        return;
      }
#endif
      static_assert(N % 2 == 0, "columns are summed in pairs");
      for (int j = 0; j < N; j += 2) {
        Vector first = Vector::Zero();
        Vector second = Vector::Zero();
        for (const FullEntry& e : full(l)) {
          const auto x = X.col(e.row);
          first += (e.value * S_inv(e.col, j)) * x;
          second += (e.value * S_inv(e.col, j + 1)) * x;
        }
        B.col(j) = first;
        B.col(j + 1) = second;
      }
    }
  }

  // The Cholesky factor L of the Schur complement H = L L^T, in the lower triangle of
  // schur_factor, and what solveSchur needs besides: L^T in its strict upper triangle (column i
  // holds row i of L) and the reciprocals of L's diagonal. False when H is not numerically
  // positive definite.
  bool factorSchur() {
    schur_factor = schur;
    bool factored = false;
#if CERTREG_HAVE_AVX2_KERNELS
    if (use_avx2) factored = sdp_kernels::choleskyAvx2(schur_factor.data(), m_);
#endif
    if (!use_avx2) {
      const Eigen::LLT<Eigen::Ref<Eigen::MatrixXd>> in_place(schur_factor);
      factored = in_place.info() == Eigen::Success;
      for (int j = 0; factored && j < m_; ++j) {
        for (int i = j + 1; i < m_; ++i) schur_factor(j, i) = schur_factor(i, j);
      }
    }
    if (!factored) return false;
    schur_reciprocal_diagonal = schur_factor.diagonal().cwiseInverse();
    return true;
  }

  // x = H^-1 v by the two triangular solves, each a column at a time: every step is one
  // multiplication and a vector update (Eigen's dynamic-size solve takes about twice as long at
  // m = 21).
  void solveSchur(const Eigen::VectorXd& v, Eigen::VectorXd& x) const {
    x = v;
#if CERTREG_HAVE_AVX2_KERNELS
    if (use_avx2) {
      sdp_kernels::solveCholeskyAvx2(schur_factor.data(), schur_reciprocal_diagonal.data(),
                                     x.data(), m_);
      return;
    }
#endif
    const Eigen::VectorXd& reciprocal = schur_reciprocal_diagonal;
    for (int j = 0; j < m_; ++j) {  // L z = v
      x(j) *= reciprocal(j);
      x.tail(m_ - j - 1) -= schur_factor.col(j).tail(m_ - j - 1) * x(j);
    }
    for (int i = m_ - 1; i >= 0; --i) {  // L^T x = z
      x(i) *= reciprocal(i);
      x.head(i) -= schur_factor.col(i).head(i) * x(i);
    }
  }

  // The Cholesky factor of a positive definite A in the lower triangle of L (its upper triangle
  // is left undefined); false when A is not numerically positive definite. At 10 x 10 with AVX2
  // the kernel's, otherwise Eigen's.
  bool factorCholesky(const Matrix& A, Matrix& L) const {
    L = A;
#if CERTREG_HAVE_AVX2_KERNELS
    if constexpr (N == 10) {
      if (use_avx2) return sdp_kernels::cholesky10Avx2(L.data());
    }
#endif
    const Eigen::LLT<Eigen::Ref<Matrix>> in_place(L);
    return in_place.info() == Eigen::Success;
  }

  // S^-1 = U_S U_S^T, its factors as matrices (a transposed expression would be evaluated into
  // a temporary at every call).
  void formInverseOfS() {
    T2 = U_S.transpose();  // free until the directions
    multiply<Shape::kLowerTriangular>(U_S, T2, S_inv);
  }

  // U = L^-T for a lower-triangular L (U upper triangular), one column at a time: row i of
  // L^-1 is (e_i - sum_{k<i} L(i, k) (row k of L^-1)) / L(i, i), a column of U.
  void invertTransposedLower(const Matrix& L, Matrix& U) {
    for (int i = 0; i < n_; ++i) {
      column.setZero();
      column(i) = 1.0;
      for (int k = 0; k < i; ++k) column -= L(i, k) * U.col(k);
      U.col(i) = column * (1.0 / L(i, i));
    }
  }

  // The primal and the dual step, {alpha_p, alpha_d}: min(1, fraction * alpha_max), alpha_max
  // the largest alpha with L L^T + alpha D PSD for (L, D) = (L_X, dX) and (L_S, dS):
  // alpha_max = -1 / lambda_min(U^T D U), U = L^-T, with lambda_min bounded from below so that
  // a step never overshoots the boundary of the cone.
  std::array<double, 2> stepLengths(double fraction) {
    reduce(U_X, dX, 0);
    reduce(U_S, dS, 1);
    tridiagonalize();
    std::array<double, 2> alpha;
    for (int lane = 0; lane < 2; ++lane) {
      const double smallest = smallestEigenvalueLowerBound(lane, -fraction);
      alpha[lane] = smallest >= -fraction ? 1.0 : -fraction / smallest;
    }
    return alpha;
  }

  // The lower triangle of U^T D U = (D U)^T U into lane `lane` of the tridiagonalisation's
  // input: both products have the triangular U as their right factor.
  void reduce(const Matrix& U, const Matrix& D, int lane) {
    multiply<Shape::kUpperTriangular>(D, U, T1);
    T2 = T1.transpose();
    multiply<Shape::kUpperTriangular>(T2, U, reduced);
    for (int j = 0; j < n_; ++j) {
      for (int i = j; i < n_; ++i) lanes[j * n_ + i][lane] = reduced(i, j);
    }
  }

  // A lower bound on lambda_min of the tridiagonal matrix in lane `lane`, or `floor` when
  // lambda_min >= floor. Laguerre's iteration on det(T - x I) from the Gershgorin bound: from
  // the left of the spectrum it rises monotonically to lambda_min (all roots are real),
  // cubically for a simple root, exactly for a multiple one. Every iterate is checked by the
  // Sturm count to lie below lambda_min(T), so rounding in the iteration never yields an
  // overshoot (T is U^T D U to the reduction's rounding, which the step fraction absorbs). It
  // stops when a step gains less than 1e-3 (relative): the step length needs no more.
  double smallestEigenvalueLowerBound(int lane, double floor) const {
    const Vector& diagonal = diagonals[lane];
    const Vector& off_diagonal = off_diagonals[lane];
    const int n = n_;
    double lower = std::numeric_limits<double>::infinity();
    for (int k = 0; k < n; ++k) {
      const double radius = (k > 0 ? std::abs(off_diagonal(k - 1)) : 0.0) +
                            (k + 1 < n ? std::abs(off_diagonal(k)) : 0.0);
      lower = std::min(lower, diagonal(k) - radius);
    }
    if (sturm(diagonal, off_diagonal, floor).below) return floor;
    // Step back from the Gershgorin bound so that T - x I is safely positive definite.
    double x = lower - 1e-12 * (std::abs(lower) + std::abs(floor)) - 1e-300;
    for (int iteration = 0; iteration < 64; ++iteration) {
      const SturmValues values = sturm(diagonal, off_diagonal, x);
      if (!values.below) break;  // rounding; the last verified x stands
      lower = x;
      const double spread = std::max(0.0, (n - 1) * (n * values.H - values.G * values.G));
      const double step = n / (values.G + std::sqrt(spread));
      if (!(step > 1e-3 * std::abs(x))) break;
      x += step;
    }
    return lower;
  }

  // Reduces both lanes' symmetric matrices A (lower triangles, column-major) to tridiagonal
  // form (diagonals, off_diagonals) by Householder reflections H A H, H = I - beta v v^T with v
  // zero above row k + 1: with p = beta A v and w = p - (beta/2)(p^T v) v, H A H = A - v w^T -
  // w v^T. The two reductions run in lockstep, every operation on a pair of lanes, which the
  // compiler turns into one vector instruction (in isolation 3.4 times as fast as the two one
  // after the other, 4% of a solve) with the same rounding.
  void tridiagonalize() {
#if CERTREG_HAVE_AVX2_KERNELS
    if constexpr (N != Eigen::Dynamic) {
      if (use_avx2) {
        sdp_kernels::tridiagonalizePairsAvx2(lanes.data(), householder.data(), work.data(), N,
                                             diagonal_pairs.data(), off_diagonal_pairs.data());
        for (int p = 0; p < 2; ++p) {
          for (int i = 0; i < N; ++i) diagonals[p](i) = diagonal_pairs[i][p];
          for (int i = 0; i + 1 < N; ++i) off_diagonals[p](i) = off_diagonal_pairs[i][p];
        }
        return;
      }
    }
#endif
    const int n = N == Eigen::Dynamic ? n_ : N;
    Lanes* a = lanes.data();
    Lanes* v = householder.data();
    Lanes* w = work.data();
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
      for (int p = 0; p < 2; ++p) off_diagonals[p](k) = sigma[p] == 0.0 ? 0.0 : alpha[p];
    }
    for (int p = 0; p < 2; ++p) {
      for (int i = 0; i < n; ++i) diagonals[p](i) = a[i * n + i][p];
      if (n >= 2) off_diagonals[p](n - 2) = a[(n - 2) * n + n - 1][p];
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
  static SturmValues sturm(const Vector& diagonal, const Vector& off_diagonal, double x) {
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

  // The rank-one polish (SdpSettings::rank_one_polish): Newton's method on
  // F(v, y) = (A(v v^T) - b, Z(y) v), Z(y) = C - A^T y, from v v^T ~ polish_X and polish_y. Its
  // Jacobian [[2 W^T, 0], [Z, -W]], W = [A_1 v ... A_m v], is singular at a solution: W^T has a
  // kernel T (directions along which A(v v^T) stays b to first order) and W one (the
  // multipliers that leave Z v alone). The step is the least-norm one on those splits:
  //   dv_N = -1/2 G^+ W F_p, G = W W^T: the part in range(W) that solves A(v v^T) = b;
  //   dv_T = -U (U^T Z U)^-1 U^T Z (v + dv_N), U a basis of T: Z (v + dv) = 0 along T;
  //   dy = W^T G^+ Z (v + dv): the least-norm change of y that zeroes the rest of Z v.
  // It converges quadratically when v v^T is the solution and Z's other eigenvalues are
  // positive (strict complementarity), and keeps y near where it started. kPolished
  // when it reaches the tolerances with Z + tau I PSD, and then X, y and S hold its solution
  // (from there it goes on while the merit exceeds polish_tolerance and still falls, and X, y
  // and S hold the last point that passed). Otherwise X, y and S are untouched: kNotPositive when
  // it met the tolerances with Z + tau I not PSD, kStopped when it stopped short (a step gains less
  // than half of the merit, max_polish_steps, a factorisation fails). `steps` counts its Newton
  // steps.
  enum class PolishOutcome { kPolished, kNotPositive, kStopped };
  PolishOutcome polishRankOne(const Matrix& C, const Eigen::VectorXd& b, double norm_b,
                              double norm_C, const SdpSettings& settings, int& steps) {
    RankOnePolish& p = polish;
    // v: polish_X's leading eigenvector by power iteration from its largest column; the rest of
    // its trace must be small beside that eigenvalue.
    const Matrix& start = polish_X;
    Eigen::Index largest = 0;
    const double trace = start.diagonal().maxCoeff(&largest) > 0.0 ? start.trace() : 0.0;
    if (!(trace > 0.0)) return PolishOutcome::kStopped;
    p.v = start.col(largest).normalized();
    for (int i = 0; i < 3; ++i) {
      p.work.noalias() = start.lazyProduct(p.v);
      p.v = p.work.normalized();
    }
    p.work.noalias() = start.lazyProduct(p.v);
    const double leading = p.v.dot(p.work);
    if (!(trace - leading <= kRankOneTail * leading)) return PolishOutcome::kStopped;
    p.v *= std::sqrt(leading);
    p.y = polish_y;
    const double tau = settings.feasibility_tolerance * (1.0 + norm_C) / (2.0 * std::sqrt(n_));
    double previous_merit = std::numeric_limits<double>::infinity();
    bool not_positive = false;  // the tolerances met with Z + tau I not PSD
    bool accepted = false;      // X, S and y hold a point that met the tolerances
    polish_projected = false;
    for (int step = 0;; ++step) {
      formDual(C, p.y, p.Z);
      p.Zv.noalias() = p.Z.lazyProduct(p.v);
      formConstraintGradients(b);
      p.work.noalias() = C.lazyProduct(p.v);
      const double primal_objective = p.v.dot(p.work);
      const double dual_objective = b.dot(p.y);
      const double primal_infeasibility = p.F.norm() / (1.0 + norm_b);
      const double relative_gap = relativeGap(primal_objective, dual_objective);
      if (!std::isfinite(primal_objective) || !std::isfinite(dual_objective))
        return PolishOutcome::kStopped;
      if (primal_infeasibility <= settings.feasibility_tolerance &&
          relative_gap <= settings.gap_tolerance) {
        p.residual = p.Z;
        p.residual.diagonal().array() += tau;
        bool positive = factorCholesky(p.residual, p.factor);
        if (!positive && projectMultipliers(C, b, primal_objective, tau, settings)) {
          positive = true;
          polish_projected = true;
        }
        if (positive) {
          X.noalias() = p.v * p.v.transpose();
          S = p.residual;
          y = p.y;
          accepted = true;
        } else {
          not_positive = true;
        }
      }
      const double complementarity = p.Zv.norm() * p.v.norm() / (1.0 + norm_C);
      const double merit = std::max({primal_infeasibility, relative_gap, complementarity});
      if (accepted && merit <= settings.polish_tolerance) return PolishOutcome::kPolished;
      // Each step must halve the merit until the tolerances are met, and lower it from there on
      // (going on to polish_tolerance, a step can gain little in Z v before the next converges).
      const bool progress = accepted ? merit < previous_merit : merit <= 0.5 * previous_merit;
      if (!progress || step >= settings.max_polish_steps) {
        if (accepted) return PolishOutcome::kPolished;
        return not_positive ? PolishOutcome::kNotPositive : PolishOutcome::kStopped;
      }
      previous_merit = merit;
      ++steps;
      if (!newtonStep()) return accepted ? PolishOutcome::kPolished : PolishOutcome::kStopped;
    }
  }

  // The multipliers of a rank-one point v v^T are not unique when W = [A_1 v ... A_m v] has a
  // kernel (redundant constraints, as in the strengthened relaxation): every y with W y = C v
  // has (C - A^T y) v = 0 and, v v^T feasible, about the same dual objective. Newton's least-norm
  // steps can end at one whose C - A^T y is indefinite beside others that are PSD. This takes
  // the interior-point iterate's y, whose S is positive definite, to that set along the metric of
  // this iteration's Schur complement H (the barrier's local norm, which keeps S nearest the
  // interior; the polish runs after H's factorisation):
  //   y' = y + H^-1 W^T (W H^-1 W^T)^+ (C - A^T y) v,
  // and is true, with p.y = y' and p.residual = C - A^T y' + tau I, when y' meets the gap
  // tolerance and C - A^T y' + tau I is PSD by a Cholesky factorisation; otherwise false,
  // leaving p.y alone.
  bool projectMultipliers(const Matrix& C, const Eigen::VectorXd& b, double primal_objective,
                          double tau, const SdpSettings& settings) {
    RankOnePolish& p = polish;
    // With H = L L^T: K = L^-1 W^T, W H^-1 W^T = K^T K and H^-1 W^T x = L^-T (K x).
    p.scaled_Wt = p.W.transpose();
    schur_factor.triangularView<Eigen::Lower>().solveInPlace(p.scaled_Wt);
    p.residual.noalias() = p.scaled_Wt.transpose() * p.scaled_Wt;
    const int rank = factorPivoted(p.residual);
    if (rank == 0) return false;
    formDual(C, y, p.residual);
    p.work.noalias() = p.residual.lazyProduct(p.v);
    solveOnPivots(rank, p.work);
    p.y_work.noalias() = p.scaled_Wt * p.work;
    schur_factor.transpose().triangularView<Eigen::Upper>().solveInPlace(p.y_work);
    p.y_work += y;
    if (relativeGap(primal_objective, b.dot(p.y_work)) > settings.gap_tolerance) return false;
    formDual(C, p.y_work, p.residual);
    p.residual.diagonal().array() += tau;
    if (!factorCholesky(p.residual, p.factor)) return false;
    p.y = p.y_work;
    return true;
  }

  // Pivoted Cholesky factorisation of a PSD M ~ L L^T, in place (M is overwritten): columns
  // while M's remaining diagonal exceeds kRankThreshold of its largest. L's rows at the pivots P
  // form a lower triangular L_P with M(P, P) = L_P L_P^T. Returns the rank, the number of
  // pivots (p.L, p.pivots).
  int factorPivoted(Matrix& M) {
    RankOnePolish& p = polish;
    const double floor = kRankThreshold * M.diagonal().maxCoeff();
    int rank = 0;
    for (; rank < n_; ++rank) {
      Eigen::Index pivot = 0;
      const double largest = M.diagonal().maxCoeff(&pivot);
      if (!(largest > floor)) break;
      p.L.col(rank) = M.col(pivot) / std::sqrt(largest);
      M.noalias() -= p.L.col(rank) * p.L.col(rank).transpose();
      M.row(pivot).setZero();
      M.col(pivot).setZero();
      p.pivots[static_cast<std::size_t>(rank)] = static_cast<int>(pivot);
    }
    return rank;
  }

  double pivotedFactor(int k, int j) const {  // L_P(k, j)
    return polish.L(polish.pivots[static_cast<std::size_t>(k)], j);
  }

  // g = x, for the factor of factorPivoted: where only M's range matters (x solves M x = g up
  // to ker M), the solution that is zero off P, x_P = L_P^-T L_P^-1 g_P.
  void solveOnPivots(int rank, Vector& g) {
    RankOnePolish& p = polish;
    for (int k = 0; k < rank; ++k) {  // L_P z = g_P
      double sum = g(p.pivots[static_cast<std::size_t>(k)]);
      for (int j = 0; j < k; ++j) sum -= pivotedFactor(k, j) * p.coefficients(j);
      p.coefficients(k) = sum / pivotedFactor(k, k);
    }
    for (int k = rank - 1; k >= 0; --k) {  // L_P^T x_P = z
      double sum = p.coefficients(k);
      for (int j = k + 1; j < rank; ++j) sum -= pivotedFactor(j, k) * p.coefficients(j);
      p.coefficients(k) = sum / pivotedFactor(k, k);
    }
    g.setZero();
    for (int k = 0; k < rank; ++k) g(p.pivots[static_cast<std::size_t>(k)]) = p.coefficients(k);
  }

  // G = W W^T = sum_k (A_k v) (A_k v)^T into polish.residual. At the fixed size a column of G
  // at a time, summed in registers (a multiple of a column of W per k), as in multiply.
  void formGram() {
    RankOnePolish& p = polish;
    if constexpr (N == Eigen::Dynamic) {
      p.residual.noalias() = p.W.lazyProduct(p.W.transpose());
    } else {
#if CERTREG_HAVE_AVX2_KERNELS
      if (use_avx2) {
        sdp_kernels::gramAvx2(p.W.data(), m_, p.residual.data());
        return;
      }
#endif
      for (int j = 0; j < N; ++j) {
        Vector sum = p.W.col(0) * p.W(j, 0);
        for (int k = 1; k < m_; ++k) sum += p.W.col(k) * p.W(j, k);
        p.residual.col(j) = sum;
      }
    }
  }

  // W = [A_1 v ... A_m v] and F_k = v^T A_k v - b_k at the polish's v.
  void formConstraintGradients(const Eigen::VectorXd& b) {
    RankOnePolish& p = polish;
    p.W.setZero();
    const bool padded = withPaddedCount([&](auto count) { addConstraintGradients<count>(); });
    for (int k = 0; k < m_; ++k) {
      if (!padded) {
        for (const FullEntry& e : full(k)) p.W(e.row, k) += e.value * p.v(e.col);
      }
      p.F(k) = p.W.col(k).dot(p.v) - b(k);  // v^T A_k v - b_k
    }
  }

  // W's columns over kCount padded terms each, in the order of the terms: a padding term adds
  // 0 * v_0 to W(0, k), which leaves it unchanged for a finite v (a sum from 0.0 is never -0).
  template <int kCount>
  void addConstraintGradients() {
    RankOnePolish& p = polish;
    for (int k = 0; k < m_; ++k) {
      const std::size_t first = static_cast<std::size_t>(k) * kCount;
      double* gradient = p.W.col(k).data();
      for (std::size_t q = first; q < first + kCount; ++q) {
        gradient[padded_rows[q]] += padded_values[q] * p.v(padded_cols[q]);
      }
    }
  }

  // One step of the polish's Newton iteration at (p.v, p.y), with p.Z, p.W and p.F formed
  // there. G's pivoted Cholesky factorisation (factorPivoted) gives its rank and, where only
  // W^T x matters (x solves G x = g up to ker G = ker W^T = T), x zero off the pivots P
  // (solveOnPivots). That leaves dv_N with a part in T, which the T equation then fixes, so dv
  // is the least-norm split's step; and dy = W^T x is the least-norm one. False when U^T Z U is
  // not numerically positive definite.
  bool newtonStep() {
    RankOnePolish& p = polish;
    formGram();  // G = W W^T into p.residual
    const int rank = factorPivoted(p.residual);
    if (rank == 0) return false;
    p.dv.setZero();  // W F, and below W^T x, a column at a time at the fixed size
    for (int k = 0; k < m_; ++k) p.dv += p.F(k) * p.W.col(k);
    solveOnPivots(rank, p.dv);
    p.dv *= -0.5;
    // T = ker(L^T): for each index q off P, u_q = 1 at q, 0 at the other indices off P, and on
    // P the solution of L_P^T u_P = -L(q, :)^T.
    const int tangent = n_ - rank;
    if (tangent > 0) {
      std::fill(p.is_pivot.begin(), p.is_pivot.end(), 0);
      for (int k = 0; k < rank; ++k) p.is_pivot[static_cast<std::size_t>(p.pivots[k])] = 1;
      int next = 0;
      for (int q = 0; q < n_; ++q) {
        if (p.is_pivot[static_cast<std::size_t>(q)] != 0) continue;
        auto u = p.U.col(next++);
        u.setZero();
        u(q) = 1.0;
        for (int k = rank - 1; k >= 0; --k) {
          double sum = -p.L(q, k);
          for (int j = k + 1; j < rank; ++j) {
            sum -= pivotedFactor(j, k) * u(p.pivots[static_cast<std::size_t>(j)]);
          }
          u(p.pivots[static_cast<std::size_t>(k)]) = sum / pivotedFactor(k, k);
        }
      }
      const auto U = p.U.leftCols(tangent);
      p.L.rightCols(tangent).noalias() = p.Z.lazyProduct(U);  // L's columns past its rank
      Eigen::Ref<Eigen::MatrixXd> hessian_block = p.hessian.topLeftCorner(tangent, tangent);
      hessian_block.noalias() = U.transpose().lazyProduct(p.L.rightCols(tangent));
      const Eigen::LLT<Eigen::Ref<Eigen::MatrixXd>> hessian(hessian_block);  // in place
      if (hessian.info() != Eigen::Success) return false;
      p.trial = p.v + p.dv;
      p.work.noalias() = p.Z.lazyProduct(p.trial);
      auto coefficients = p.coefficients.head(tangent);
      coefficients.noalias() = U.transpose() * p.work;
      hessian.solveInPlace(coefficients);
      p.dv.noalias() -= U * coefficients;
    }
    p.v += p.dv;
    p.work.noalias() = p.Z.lazyProduct(p.v);
    solveOnPivots(rank, p.work);
    for (int k = 0; k < m_; ++k) p.y(k) += p.W.col(k).dot(p.work);
    return true;
  }

  static constexpr double kRankOneTail = 0.3;     // trace - lambda_1 <= 0.3 lambda_1
  static constexpr double kRankThreshold = 1e-4;  // rank: diagonal above 1e-4 of its largest
  struct RankOnePolish {
    Matrix Z, residual, L, hessian, U, factor;
    Vector v, Zv, dv, trial, work, coefficients;
    Eigen::VectorXd y, F, y_work;
    Eigen::Matrix<double, N, Eigen::Dynamic> W;
    Eigen::Matrix<double, Eigen::Dynamic, N> scaled_Wt;  // L^-1 W^T, H = L L^T
    std::vector<int> pivots;
    std::vector<char> is_pivot;
  };
  RankOnePolish polish;
  Matrix polish_X;                // the polish's start: v from its leading eigenpair
  Eigen::VectorXd polish_y;       // and its multipliers
  bool polish_projected = false;  // the last polish took a point with projected multipliers

  int n_ = -1;
  int m_ = -1;
  bool use_avx2 = false;  // SdpKernels::kFastest on a CPU with AVX2 and FMA
  // The constraints the tables were built from, for sameConstraints (constraints_n = -1: none).
  int constraints_n = -1;
  std::vector<SparseSymmetricMatrix::Entry> constraint_entries;
  std::vector<std::size_t> constraint_sizes;
  std::vector<FullEntry> terms;   // both triangles of every A_k, A_0's first
  std::vector<int> term_offsets;  // A_k's in terms[term_offsets[k], term_offsets[k + 1])
  std::vector<AdjointTerm> adjoint_terms;
  std::vector<AdjointElement> adjoint_elements;
  std::vector<int> adjoint_constraints;
  std::vector<double> adjoint_values;
  std::vector<int> adjoint_uncovered;  // offsets of the elements no A_k has
  // The same terms, padded_count to each A_k (A_k's from k * padded_count), padded with zero
  // values at offset 0; padded_count is 0 when some A_k has more than kMostPaddedTerms.
  static constexpr int kMostPaddedTerms = 8;
  int padded_count = 0;
  std::vector<double> padded_values;
  std::vector<int> padded_transposed;
  std::vector<int> padded_rows;  // and each term's row and column
  std::vector<int> padded_cols;
  Matrix X, S, S_inv, U_X, U_S, Rd, G, K, B, dX, dS, dX_aff, dS_aff, T1, T2, reduced, best_X,
      best_S;
  Eigen::VectorXd y, dy, rp, base, A_S_inv, rhs, Av, refinement, best_y;
  using Lanes = std::array<double, 2>;  // the primal and the dual step's reductions
  // n (or n * n) lanes: in place at a fixed size, allocated once (resize) at a dynamic one.
  static constexpr std::size_t kSize = N == Eigen::Dynamic ? 1 : static_cast<std::size_t>(N);
  template <std::size_t kCount>
  using LaneStorage =
      std::conditional_t<N == Eigen::Dynamic, std::vector<Lanes>, std::array<Lanes, kCount>>;
  LaneStorage<kSize * kSize> lanes;
  LaneStorage<kSize> householder, work;
  LaneStorage<kSize> diagonal_pairs, off_diagonal_pairs;  // the AVX2 kernel's T
  std::array<Vector, 2> diagonals, off_diagonals;
  Vector column;  // L^-T
  Eigen::MatrixXd schur, schur_factor, unshifted_schur;
  Eigen::VectorXd schur_reciprocal_diagonal, correction;
  Matrix L_X, L_S;  // the Cholesky factors of X and S (lower triangles)
};

template <int N>
SdpSolution solveWith(Iterates<N>& w, const SdpProblem& problem, const SdpSettings& settings) {
  using Matrix = typename Iterates<N>::Matrix;
  const int n = static_cast<int>(problem.C.rows());
  const int m = static_cast<int>(problem.A.size());
  w.resize(n, m);
  w.setConstraints(problem.A);
  w.use_avx2 = settings.kernels == SdpKernels::kFastest && sdp_kernels::haveAvx2();
  const Matrix C = problem.C;
  const Eigen::VectorXd& b = problem.b;
  const double norm_b = b.norm();
  const double norm_C = C.norm();
  const double sqrt_n = std::sqrt(static_cast<double>(n));

  bool factors_current = false;  // L_X and L_S hold the factors of X and S
  // The solver's own start, an infeasible X = xi I, S = eta I, y = 0 scaled to the data (as in
  // SDPT3).
  auto ownStart = [&] {
    double xi = 1.0;
    double eta = 1.0 + norm_C;
    for (int k = 0; k < m; ++k) {
      double norm_A = 0.0;
      for (const auto& e : w.full(k)) norm_A += e.value * e.value;
      norm_A = std::sqrt(norm_A);
      xi = std::max(xi, sqrt_n * (1.0 + std::abs(b(k))) / (1.0 + norm_A));
      eta = std::max(eta, 1.0 + norm_A);
    }
    eta /= sqrt_n;
    w.X = xi * Matrix::Identity(n, n);
    w.S = eta * Matrix::Identity(n, n);
    w.y.setZero();
    factors_current = false;
  };
  bool given_start = false;  // the iterates come from problem.start_X and start_y
  if (problem.start_X.rows() == n && problem.start_X.cols() == n && problem.start_y.size() == m &&
      problem.start_X.allFinite() && problem.start_y.allFinite() &&
      problem.start_X == problem.start_X.transpose()) {
    w.formDual(C, problem.start_y, w.T1);
    w.T2 = problem.start_X;
    if (w.factorCholesky(w.T2, w.L_X) && w.factorCholesky(w.T1, w.L_S)) {
      w.X = w.T2;
      w.S = w.T1;
      w.y = problem.start_y;
      factors_current = true;
      given_start = true;
    }
  }
  if (!given_start) ownStart();

  SdpSolution solution;
  double previous_alpha_p = 1.0;
  double previous_alpha_d = 1.0;
  double best_merit = std::numeric_limits<double>::infinity();
  double next_polish_merit = std::numeric_limits<double>::infinity();
  int iterations_without_progress = 0;
  auto keepBest = [&](double merit) {
    if (merit < 0.9 * best_merit) {
      iterations_without_progress = 0;
    } else {
      ++iterations_without_progress;
    }
    if (merit < best_merit) {
      best_merit = merit;
      w.best_X = w.X;
      w.best_S = w.S;
      w.best_y = w.y;
    }
  };
  // A factorisation that fails once the iterates are already accurate is the precision floor.
  auto failure = [&] {
    return best_merit <= 1e-8 ? SdpStatus::kStalled : SdpStatus::kNumericalFailure;
  };
  auto finish = [&](SdpStatus status, int iterations, bool use_best) {
    solution.status = status;
    solution.iterations = iterations;
    if (use_best && std::isfinite(best_merit)) {
      w.X = w.best_X;
      w.S = w.best_S;
      w.y = w.best_y;
    }
    solution.X = w.X;
    solution.S = w.S;
    solution.y = w.y;
    w.applyA(w.X, w.Av);
    w.applyAdjoint(w.y, w.Rd);
    solution.primal_objective = C.cwiseProduct(w.X).sum();
    solution.dual_objective = b.dot(w.y);
    solution.primal_infeasibility = (w.Av - b).norm() / (1.0 + norm_b);
    solution.dual_infeasibility = (C - w.S - w.Rd).norm() / (1.0 + norm_C);
    solution.relative_gap = relativeGap(solution.primal_objective, solution.dual_objective);
    return solution;
  };

  for (int iteration = 0;;) {  // counts the steps taken
    // Residuals and the stopping test.
    w.applyA(w.X, w.Av);
    w.rp = b - w.Av;
    w.applyAdjoint(w.y, w.Rd);
    w.Rd = C - w.S - w.Rd;
    const double primal_objective = C.cwiseProduct(w.X).sum();
    const double dual_objective = b.dot(w.y);
    const double primal_infeasibility = w.rp.norm() / (1.0 + norm_b);
    const double dual_infeasibility = w.Rd.norm() / (1.0 + norm_C);
    const double relative_gap = relativeGap(primal_objective, dual_objective);
    if (!std::isfinite(primal_objective) || !std::isfinite(dual_objective)) {
      return finish(SdpStatus::kNumericalFailure, iteration, true);
    }
    if (relative_gap <= settings.gap_tolerance &&
        primal_infeasibility <= settings.feasibility_tolerance &&
        dual_infeasibility <= settings.feasibility_tolerance) {
      return finish(SdpStatus::kOptimal, iteration, false);
    }
    // Rays: b^T y growing while A^T y + S = C - Rd stays bounded proves primal infeasibility;
    // <C, X> falling while A(X) stays bounded proves dual infeasibility.
    if (dual_objective > 0.0 && dual_objective > settings.infeasibility_ratio * (C - w.Rd).norm()) {
      return finish(SdpStatus::kPrimalInfeasible, iteration, false);
    }
    if (primal_objective < 0.0 && -primal_objective > settings.infeasibility_ratio * w.Av.norm()) {
      return finish(SdpStatus::kDualInfeasible, iteration, false);
    }
    const double merit = std::max({relative_gap, primal_infeasibility, dual_infeasibility});
    keepBest(merit);
    if (given_start && settings.start_stall_iterations > 0 &&
        iterations_without_progress >= settings.start_stall_iterations) {
      // The given start led nowhere (steps cut short at the boundary of the cone, poorly
      // centred): from the solver's own, as if it had none; the iterations go on counting.
      given_start = false;
      solution.start_abandoned = true;
      ownStart();
      best_merit = std::numeric_limits<double>::infinity();
      next_polish_merit = std::numeric_limits<double>::infinity();
      iterations_without_progress = 0;
      previous_alpha_p = 1.0;
      previous_alpha_d = 1.0;
      continue;
    }
    if (iterations_without_progress >= settings.stall_iterations) {
      return finish(SdpStatus::kStalled, iteration, true);
    }
    if (iteration >= settings.max_iterations) {
      return finish(SdpStatus::kIterationLimit, iteration, true);
    }

    if (!factors_current) {
      if (!w.factorCholesky(w.S, w.L_S) || !w.factorCholesky(w.X, w.L_X)) {
        return finish(failure(), iteration, true);
      }
    }
    factors_current = false;
    w.invertTransposedLower(w.L_S, w.U_S);
    w.invertTransposedLower(w.L_X, w.U_X);
    w.formInverseOfS();
    w.formSchurComplement();
    // Near the optimum X approaches low rank and H loses definiteness to rounding: retry with
    // a diagonal shift growing from the rounding level.
    bool factored = w.factorSchur();
    const bool shifted = !factored;
    if (shifted) w.unshifted_schur = w.schur;
    for (double shift = 1e-14; !factored && shift < 1e-6; shift *= 100.0) {
      w.schur.diagonal().array() += shift * w.schur.diagonal().maxCoeff();
      factored = w.factorSchur();
    }
    if (!factored) return finish(failure(), iteration, true);
    const double mu = w.X.cwiseProduct(w.S).sum() / n;

    // HKM: dX = sigma mu S^-1 - X - X dS S^-1 (- dX_aff dS_aff S^-1), dS = Rd - A^T dy, and
    // A(dX) = rp gives H dy = b + A(X Rd S^-1) - sigma mu A(S^-1) (+ A(dX_aff dS_aff S^-1)).
    w.multiply(w.X, w.Rd, w.T1);
    w.multiply(w.T1, w.S_inv, w.G);
    w.applyA(w.G, w.base);
    w.base += b;
    w.applyA(w.S_inv, w.A_S_inv);

    auto direction = [&](double sigma_mu, bool corrector) {
      w.rhs = w.base - sigma_mu * w.A_S_inv;
      if (corrector) {
        w.multiply(w.dX_aff, w.dS_aff, w.T1);
        w.multiply(w.T1, w.S_inv, w.K);
        w.applyA(w.K, w.Av);
        w.rhs += w.Av;
      }
      w.solveSchur(w.rhs, w.dy);
      // The shift perturbs the Newton system, and A(dX) = rp with it: left alone, the primal
      // residual grows with every shifted step. One step of iterative refinement against the
      // unshifted H removes most of that error (of 400 random registration SDPs, 120 stalled
      // short of 1e-10 without it, 11 with it; further steps gain nothing).
      if (shifted) {
        w.refinement.noalias() = w.rhs - w.unshifted_schur * w.dy;
        w.solveSchur(w.refinement, w.correction);
        w.dy += w.correction;
      }
      w.applyAdjoint(w.dy, w.dS);
      w.dS = w.Rd - w.dS;
      w.multiply(w.X, w.dS, w.T1);
      w.multiply(w.T1, w.S_inv, w.T2);
      w.dX = sigma_mu * w.S_inv - w.X - w.T2;
      if (corrector) w.dX -= w.K;
      w.T1 = 0.5 * (w.dX + w.dX.transpose());
      w.dX = w.T1;
    };

    // Predictor (sigma = 0), then Mehrotra's centring sigma = (mu_aff / mu)^3 with the corrector.
    // Near the optimum the steps of registration SDPs stop at about 0.87 of the way to the
    // boundary, held there by poorly centred iterates (lambda(X S) / mu from 0.03 to 5), not by
    // sigma: there sigma = mu_aff / mu, more centring, gains more per step (on 400 random
    // registration SDPs 0.6 iterations fewer to 1e-9 and 1e-10, 0.04 more to 1e-4).
    // mu_aff is evaluated at the previous iteration's step lengths (without the step fraction)
    // rather than at the predictor's own: two eigenvalue bounds fewer per iteration, which
    // costs no iteration at moderate accuracy and about one at 1e-9 (certreg_bench).
    direction(0.0, false);
    const double alpha_p_aff = std::min(1.0, previous_alpha_p / settings.step_fraction);
    const double alpha_d_aff = std::min(1.0, previous_alpha_d / settings.step_fraction);
    const double mu_aff =
        (w.X + alpha_p_aff * w.dX).cwiseProduct(w.S + alpha_d_aff * w.dS).sum() / n;
    const double centring_power = relative_gap < settings.linear_centring_gap ? 1.0 : 3.0;
    const double sigma = std::clamp(std::pow(mu_aff / mu, centring_power), 0.0, 1.0);
    w.dX_aff = w.dX;
    w.dS_aff = w.dS;
    direction(sigma * mu, true);
    // The rank-one polish from the corrector's full step X + dX, y + dy, an extrapolation toward
    // the optimum much nearer rank one than X: on half of the benchmark's SDPs that of the first
    // iteration is within the polish's rank-one test (its trace outside the leading eigenvalue
    // 0.002 to 0.3 of it, X's 0.5 to 2). From it rather than from the predictor's full step
    // once the merit is small: on the benchmark's SDPs 3.84 -> 3.66 iterations from the default
    // start, 1.97 -> 1.94 from the relaxation's; on 3200 random SDPs 4.92 -> 4.74.
    if (settings.rank_one_polish && merit <= next_polish_merit) {
      w.polish_X = w.X + w.dX;
      w.polish_y = w.y + w.dy;
      const auto outcome = w.polishRankOne(C, b, norm_b, norm_C, settings, solution.polish_steps);
      if (outcome == Iterates<N>::PolishOutcome::kPolished) {
        solution.polished = true;
        solution.multipliers_projected = w.polish_projected;
        return finish(SdpStatus::kOptimal, iteration + 1, false);
      }
      // A rank-one point with C - A^T y not PSD is a stationary point that is not optimal (an
      // early attempt may reach one on a tight SDP too); a relaxation that is not tight leads
      // there again and again, at several Newton steps an attempt, so the next attempt waits for
      // a merit smaller by 1e4.
      const bool not_positive = outcome == Iterates<N>::PolishOutcome::kNotPositive;
      next_polish_merit = merit * (not_positive ? 1e-4 : 0.5);
    }
    auto [alpha_p, alpha_d] = w.stepLengths(settings.step_fraction);
    if (!std::isfinite(alpha_p) || !std::isfinite(alpha_d)) {
      return finish(SdpStatus::kNumericalFailure, iteration, true);
    }
    // Near the optimum a full dual step beside a shortened primal one drives the small
    // eigenvalues of S below mu / lambda(X), and the next primal steps shorten further: there
    // both take the shorter step.
    if (relative_gap < settings.equal_steps_gap) alpha_p = alpha_d = std::min(alpha_p, alpha_d);
    previous_alpha_p = alpha_p;
    previous_alpha_d = alpha_d;
    w.X += alpha_p * w.dX;
    w.y += alpha_d * w.dy;
    w.S += alpha_d * w.dS;
    ++iteration;
  }
}

// The solver's preconditions (SdpSolver::solve): what it reads is inside the arrays and finite.
bool readable(const SdpProblem& problem) {
  const Eigen::Index n = problem.C.rows();
  if (n < 1 || problem.C.cols() != n || !problem.C.allFinite()) return false;
  if (problem.b.size() != static_cast<Eigen::Index>(problem.A.size()) || !problem.b.allFinite()) {
    return false;
  }
  for (const SparseSymmetricMatrix& A_k : problem.A) {
    for (const SparseSymmetricMatrix::Entry& e : A_k.entries) {
      if (e.row < 0 || e.row >= n || e.col < 0 || e.col >= n || !std::isfinite(e.value)) {
        return false;
      }
    }
  }
  return true;
}

}  // namespace

struct SdpSolver::Workspace {
  Iterates<10> registration_size;
  Iterates<Eigen::Dynamic> any_size;
};

SdpSolver::SdpSolver(SdpSettings settings)
    : settings_(settings), workspace_(std::make_unique<Workspace>()) {}
SdpSolver::~SdpSolver() = default;
SdpSolver::SdpSolver(SdpSolver&&) noexcept = default;
SdpSolver& SdpSolver::operator=(SdpSolver&&) noexcept = default;

SdpSolution SdpSolver::solve(const SdpProblem& problem, const SdpSettings& settings) {
  if (!readable(problem)) {
    SdpSolution solution;
    solution.status = SdpStatus::kInvalidProblem;
    return solution;
  }
  if (problem.C.rows() == 10) return solveWith(workspace_->registration_size, problem, settings);
  return solveWith(workspace_->any_size, problem, settings);
}

}  // namespace certreg
