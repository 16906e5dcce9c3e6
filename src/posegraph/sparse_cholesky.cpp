#include "sparse_cholesky.hpp"

#include <cholmod.h>

#include <vector>

namespace certreg {

namespace {

using Lower = Eigen::SparseMatrix<double, Eigen::ColMajor, int>;

// A view of a compressed column-major matrix for CHOLMOD, without a copy.
cholmod_sparse viewOf(Lower& lower, int symmetry) {
  cholmod_sparse view{};
  view.nrow = static_cast<size_t>(lower.rows());
  view.ncol = static_cast<size_t>(lower.cols());
  view.nzmax = static_cast<size_t>(lower.nonZeros());
  view.p = lower.outerIndexPtr();
  view.i = lower.innerIndexPtr();
  view.x = lower.valuePtr();
  view.stype = symmetry;
  view.itype = CHOLMOD_INT;
  view.xtype = CHOLMOD_REAL;
  view.dtype = CHOLMOD_DOUBLE;
  view.sorted = 1;
  view.packed = 1;
  return view;
}

}  // namespace

struct SparseCholesky::State {
  cholmod_common common{};
  cholmod_factor* factor = nullptr;
  std::vector<int> outer, inner;  // the analysed pattern
  bool factored = false;

  State() {
    cholmod_start(&common);
    common.print = 0;  // failures are reported by the return value, not on stdout
    common.supernodal = CHOLMOD_SUPERNODAL;
    common.final_ll = 1;  // L L^T either way
  }
  ~State() {
    if (factor != nullptr) cholmod_free_factor(&factor, &common);
    cholmod_finish(&common);
  }
};

SparseCholesky::SparseCholesky() : state_(std::make_unique<State>()) {}
SparseCholesky::~SparseCholesky() = default;

bool SparseCholesky::factorize(const Eigen::SparseMatrix<double>& A) {
  Lower lower = A.triangularView<Eigen::Lower>();
  lower.makeCompressed();
  cholmod_sparse view = viewOf(lower, -1);
  State& state = *state_;
  const std::vector<int> outer(lower.outerIndexPtr(),
                               lower.outerIndexPtr() + lower.outerSize() + 1);
  const std::vector<int> inner(lower.innerIndexPtr(), lower.innerIndexPtr() + lower.nonZeros());
  const bool same_pattern = state.factor != nullptr && outer == state.outer && inner == state.inner;
  if (!same_pattern) {
    if (state.factor != nullptr) cholmod_free_factor(&state.factor, &state.common);
    state.factor = cholmod_analyze(&view, &state.common);
    if (state.factor == nullptr) return state.factored = false;
    state.outer = outer;
    state.inner = inner;
  }
  const int ok = cholmod_factorize(&view, state.factor, &state.common);
  state.factored =
      ok == 1 && state.common.status == CHOLMOD_OK && state.factor->minor == state.factor->n;
  return state.factored;
}

Eigen::MatrixXd SparseCholesky::solve(const Eigen::MatrixXd& B) const {
  State& state = *state_;
  cholmod_dense right{};
  right.nrow = static_cast<size_t>(B.rows());
  right.ncol = static_cast<size_t>(B.cols());
  right.nzmax = right.nrow * right.ncol;
  right.d = right.nrow;
  right.x = const_cast<double*>(B.data());  // read only
  right.xtype = CHOLMOD_REAL;
  right.dtype = CHOLMOD_DOUBLE;
  cholmod_dense* solution = cholmod_solve(CHOLMOD_A, state.factor, &right, &state.common);
  Eigen::MatrixXd X = Eigen::Map<const Eigen::MatrixXd>(static_cast<const double*>(solution->x),
                                                        B.rows(), B.cols());
  cholmod_free_dense(&solution, &state.common);
  return X;
}

Eigen::VectorXi SparseCholesky::permutation() const {
  const cholmod_factor* factor = state_->factor;
  if (factor == nullptr) return Eigen::VectorXi();
  return Eigen::Map<const Eigen::VectorXi>(static_cast<const int*>(factor->Perm),
                                           static_cast<Eigen::Index>(factor->n));
}

SparseCholesky::Factor SparseCholesky::factor() const {
  State& state = *state_;
  Factor factor;
  cholmod_factor* copy = cholmod_copy_factor(state.factor, &state.common);
  cholmod_sparse* L = cholmod_factor_to_sparse(copy, &state.common);
  const int n = static_cast<int>(L->ncol);
  factor.L = Eigen::Map<const Lower>(n, n, static_cast<int>(static_cast<const int*>(L->p)[n]),
                                     static_cast<const int*>(L->p), static_cast<const int*>(L->i),
                                     static_cast<const double*>(L->x));
  factor.permutation = Eigen::Map<const Eigen::VectorXi>(static_cast<const int*>(copy->Perm), n);
  cholmod_free_sparse(&L, &state.common);
  cholmod_free_factor(&copy, &state.common);
  return factor;
}

}  // namespace certreg
