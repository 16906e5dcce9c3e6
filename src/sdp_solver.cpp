#include "certreg/sdp_solver.hpp"

#include <cmath>
#include <memory>

#include "sdp/interior_point.hpp"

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
  sdp::InteriorPoint<10> registration_size;  // fixed-size code for the registration SDP
  sdp::InteriorPoint<Eigen::Dynamic> any_size;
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
  if (problem.C.rows() == 10) return workspace_->registration_size.solve(problem, settings);
  return workspace_->any_size.solve(problem, settings);
}

}  // namespace certreg
