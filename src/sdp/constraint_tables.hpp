#pragma once

// The constraints A_k of an SDP in the layouts the interior-point method reads them in, and the
// products with them: A(M) = (<A_k, M>)_k, the adjoint A^T v = sum_k v_k A_k and the dual matrix
// Z = C - A^T v.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <type_traits>
#include <vector>

#include "certreg/sdp_solver.hpp"
#include "sdp/small_dense.hpp"

namespace certreg::sdp {

template <int N>
class ConstraintTables {
 public:
  using Matrix = SquareMatrix<N>;

  // The nonzeros of A_k, both triangles.
  struct TermRange {
    const Term* first;
    const Term* last;
    const Term* begin() const { return first; }
    const Term* end() const { return last; }
    int size() const { return static_cast<int>(last - first); }
  };

  // Every A_k's terms padded with zeros to the same even count `count` (A_k's from
  // k * count), padded with zero values at offset 0; count is 0 when some A_k has more than
  // kMostPaddedTerms.
  struct PaddedTerms {
    int count = 0;
    std::vector<double> values;
    std::vector<int> transposed;  // offset of (col, row), as Term::transposed
    std::vector<int> rows;
    std::vector<int> cols;
  };

  // The tables of the A_k's terms for n x n matrices; kept when A is the last call's (the
  // registration solves its relaxation's constraints again and again, and comparing them costs
  // less than building).
  void set(const std::vector<SparseSymmetricMatrix>& A, int n) {
    if (n == n_ && sameConstraints(A)) return;
    n_ = n;
    m_ = static_cast<int>(A.size());
    constraint_entries_.clear();
    constraint_sizes_.clear();
    for (const SparseSymmetricMatrix& A_k : A) {
      constraint_sizes_.push_back(A_k.entries.size());
      constraint_entries_.insert(constraint_entries_.end(), A_k.entries.begin(), A_k.entries.end());
    }
    std::size_t count = 0;  // exactly the terms below: `terms_` holds no other constraints'
    for (const SparseSymmetricMatrix& A_k : A) {
      for (const SparseSymmetricMatrix::Entry& e : A_k.entries) count += e.row == e.col ? 1 : 2;
    }
    terms_.resize(count);
    term_offsets_.resize(A.size() + 1);
    Term* next = terms_.data();
    for (std::size_t k = 0; k < A.size(); ++k) {
      term_offsets_[k] = static_cast<int>(next - terms_.data());
      for (const SparseSymmetricMatrix::Entry& e : A[k].entries) {
        *next++ = {e.row, e.col, e.value, e.row * n_ + e.col};
        if (e.row != e.col) *next++ = {e.col, e.row, e.value, e.col * n_ + e.row};
      }
    }
    term_offsets_[A.size()] = static_cast<int>(next - terms_.data());
    buildAdjointTables();
    buildPaddedTerms();
  }

  int count() const { return m_; }  // m, the number of constraints
  TermRange full(int k) const {
    return {terms_.data() + term_offsets_[static_cast<std::size_t>(k)],
            terms_.data() + term_offsets_[static_cast<std::size_t>(k) + 1]};
  }
  const PaddedTerms& padded() const { return padded_; }

  // Calls f(std::integral_constant<int, padded().count>) and is true when the terms are padded
  // (padded().count > 0), for the kernels unrolled to each count.
  template <class F>
  bool withPaddedCount(F f) const {
    switch (padded_.count) {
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

  // out_k = <A_k, M> = trace(A_k M), for any square M.
  void applyA(const Matrix& M, Eigen::VectorXd& out) const {
    const bool padded = withPaddedCount([&](auto count) { applyPadded<count>(M, out); });
    if (padded) return;
    for (int k = 0; k < m_; ++k) {
      double sum = 0.0;
      for (const Term& e : full(k)) sum += e.value * M.data()[e.transposed];
      out(k) = sum;
    }
  }

  // Y = sum_k v_k A_k.
  void applyAdjoint(const Eigen::VectorXd& v, Matrix& Y) const {
    for (const int index : adjoint_uncovered_) Y.data()[index] = 0.0;
    forEachAdjointElement(v, [&](int index, int mirror, double sum) {
      Y.data()[index] = sum;
      Y.data()[mirror] = sum;
    });
  }

  // Z = C - sum_k v_k A_k, the dual matrix of multipliers v.
  void formDual(const Matrix& C, const Eigen::VectorXd& v, Matrix& Z) const {
    for (const int index : adjoint_uncovered_) Z.data()[index] = C.data()[index];
    forEachAdjointElement(v, [&](int index, int mirror, double sum) {
      Z.data()[index] = C.data()[index] - sum;
      Z.data()[mirror] = C.data()[mirror] - sum;
    });
  }

 private:
  // An element (i, j), i >= j, of the adjoint that one A_k alone has: offsets `index` of (i, j)
  // and `mirror` of (j, i), that k and its value there.
  struct AdjointTerm {
    int index;
    int mirror;
    int constraint;
    double value;
  };
  // An element that several A_k have: their k and values in adjoint_constraints_,
  // adjoint_values_[first, last).
  struct AdjointElement {
    int index;
    int mirror;
    int first;
    int last;
  };

  static constexpr int kMostPaddedTerms = 8;  // beyond it the unrolled kernels gain nothing

  bool sameConstraints(const std::vector<SparseSymmetricMatrix>& A) const {
    if (A.size() != constraint_sizes_.size()) return false;
    const SparseSymmetricMatrix::Entry* cached = constraint_entries_.data();
    for (std::size_t k = 0; k < A.size(); ++k) {
      if (A[k].entries.size() != constraint_sizes_[k]) return false;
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

  // The adjoint's terms by element of the lower triangle, in the order of `terms_`: a counting
  // sort of the terms with row >= col on their element, one pass over the terms.
  void buildAdjointTables() {
    const std::size_t elements = static_cast<std::size_t>(n_) * static_cast<std::size_t>(n_);
    std::vector<int> element_first(elements + 1, 0);  // by offset j * n + i of (i, j)
    const auto offset_of = [this](const Term& e) {    // of (e.row, e.col)
      return static_cast<std::size_t>(e.col) * static_cast<std::size_t>(n_) +
             static_cast<std::size_t>(e.row);
    };
    for (const Term& e : terms_) {
      if (e.row >= e.col) ++element_first[offset_of(e) + 1];
    }
    for (std::size_t offset = 0; offset < elements; ++offset) {
      element_first[offset + 1] += element_first[offset];
    }
    std::vector<int> next(element_first.begin(), element_first.end() - 1);
    std::vector<int> constraint(static_cast<std::size_t>(element_first[elements]));
    std::vector<double> value(constraint.size());
    for (int k = 0; k < m_; ++k) {
      for (const Term& e : full(k)) {
        if (e.row < e.col) continue;
        const auto slot = static_cast<std::size_t>(next[offset_of(e)]++);
        constraint[slot] = k;
        value[slot] = e.value;
      }
    }
    adjoint_terms_.clear();
    adjoint_elements_.clear();
    adjoint_constraints_.clear();
    adjoint_values_.clear();
    adjoint_uncovered_.clear();
    for (int j = 0; j < n_; ++j) {
      for (int i = j; i < n_; ++i) {
        const int index = j * n_ + i;
        const int mirror = i * n_ + j;
        const int begin = element_first[static_cast<std::size_t>(index)];
        const int end = element_first[static_cast<std::size_t>(index) + 1];
        if (end == begin) {
          adjoint_uncovered_.push_back(index);
          if (mirror != index) adjoint_uncovered_.push_back(mirror);
        } else if (end == begin + 1) {
          const auto only = static_cast<std::size_t>(begin);
          adjoint_terms_.push_back({index, mirror, constraint[only], value[only]});
        } else {
          const int first = static_cast<int>(adjoint_values_.size());
          adjoint_constraints_.insert(adjoint_constraints_.end(), constraint.begin() + begin,
                                      constraint.begin() + end);
          adjoint_values_.insert(adjoint_values_.end(), value.begin() + begin, value.begin() + end);
          adjoint_elements_.push_back({index, mirror, first, first + (end - begin)});
        }
      }
    }
    // By their count of terms, so that the loop over an element's terms runs the same count
    // many times in a row, which the branch predictor follows.
    std::stable_sort(adjoint_elements_.begin(), adjoint_elements_.end(),
                     [](const AdjointElement& a, const AdjointElement& b) {
                       return a.last - a.first < b.last - b.first;
                     });
  }

  void buildPaddedTerms() {
    int most = 0;
    for (int k = 0; k < m_; ++k) most = std::max(most, full(k).size());
    PaddedTerms& p = padded_;
    p.count = most <= kMostPaddedTerms ? (most + 1) / 2 * 2 : 0;
    const std::size_t slots = static_cast<std::size_t>(m_) * static_cast<std::size_t>(p.count);
    p.values.assign(slots, 0.0);
    p.transposed.assign(slots, 0);
    p.rows.assign(slots, 0);
    p.cols.assign(slots, 0);
    for (int k = 0; k < m_ && p.count > 0; ++k) {
      std::size_t slot = static_cast<std::size_t>(k) * static_cast<std::size_t>(p.count);
      for (const Term& e : full(k)) {
        p.values[slot] = e.value;
        p.transposed[slot] = e.transposed;
        p.rows[slot] = e.row;
        p.cols[slot++] = e.col;
      }
    }
  }

  // applyA over kCount padded terms each, in one chain as term by term: a padding term adds
  // 0 * M(0, 0), which leaves a sum from 0.0 unchanged for a finite M (such a sum is never -0).
  template <int kCount>
  void applyPadded(const Matrix& M, Eigen::VectorXd& out) const {
    const double* m = M.data();
    for (int k = 0; k < m_; ++k) {
      const std::size_t first = static_cast<std::size_t>(k) * kCount;
      const double* value = padded_.values.data() + first;
      const int* transposed = padded_.transposed.data() + first;
      double sum = 0.0;
      for (int q = 0; q < kCount; ++q) sum += value[q] * m[transposed[q]];
      out(k) = sum;
    }
  }

  // store(index, mirror, (sum_k v_k A_k)(i, j)) for each element (i, j), i >= j, that some A_k
  // has, summed from 0.0 over its terms in the order of `terms_` (as adding term by term into a
  // zeroed Y, without waiting on the store of a previous term to the same element). (i, j) and
  // (j, i) have the same terms in the same order, so one sum serves both.
  template <class Store>
  void forEachAdjointElement(const Eigen::VectorXd& v, Store store) const {
    for (const AdjointTerm& term : adjoint_terms_) {
      store(term.index, term.mirror, 0.0 + v(term.constraint) * term.value);  // never -0
    }
    for (const AdjointElement& element : adjoint_elements_) {
      double sum = 0.0;
      for (int q = element.first; q < element.last; ++q) {
        sum += v(adjoint_constraints_[static_cast<std::size_t>(q)]) *
               adjoint_values_[static_cast<std::size_t>(q)];
      }
      store(element.index, element.mirror, sum);
    }
  }

  int n_ = -1;  // -1: no tables yet
  int m_ = 0;
  // The constraints the tables were built from, for sameConstraints.
  std::vector<SparseSymmetricMatrix::Entry> constraint_entries_;
  std::vector<std::size_t> constraint_sizes_;
  std::vector<Term> terms_;        // both triangles of every A_k, A_0's first
  std::vector<int> term_offsets_;  // A_k's in terms_[term_offsets_[k], term_offsets_[k + 1])
  std::vector<AdjointTerm> adjoint_terms_;
  std::vector<AdjointElement> adjoint_elements_;
  std::vector<int> adjoint_constraints_;
  std::vector<double> adjoint_values_;
  std::vector<int> adjoint_uncovered_;  // offsets of the elements no A_k has
  PaddedTerms padded_;
};

}  // namespace certreg::sdp
