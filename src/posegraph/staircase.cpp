#include "staircase.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/QR>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <limits>

namespace certreg {

namespace {

using Matrix = Eigen::MatrixXd;

constexpr double kInitialRadius = 1.0;  // of the trust region, in the Frobenius norm
constexpr int kMaxInnerIterations = 1000;
constexpr int kEscapeHalvings = 40;

Eigen::Index blockCount(const Matrix& Y) { return Y.cols() / 3; }

double inner(const Matrix& A, const Matrix& B) { return (A.array() * B.array()).sum(); }

Eigen::Matrix3d symmetricPart(const Eigen::Matrix3d& A) { return 0.5 * (A + A.transpose()); }

// V_i - Y_i sym(Y_i^T V_i): V on the tangent space of St(3, r)^n at Y.
Matrix project(const Matrix& Y, const Matrix& V) {
  Matrix P = V;
  for (Eigen::Index i = 0; i < blockCount(Y); ++i) {
    const Eigen::Matrix3d S = Y.middleCols<3>(3 * i).transpose() * V.middleCols<3>(3 * i);
    P.middleCols<3>(3 * i) -= Y.middleCols<3>(3 * i) * symmetricPart(S);
  }
  return P;
}

// Each block of Y + V to the orthonormal factor of its thin QR with a positive diagonal.
Matrix retract(const Matrix& Y, const Matrix& V) {
  Matrix moved = Y + V;
  const Eigen::Index r = Y.rows();
  for (Eigen::Index i = 0; i < blockCount(Y); ++i) {
    const Eigen::HouseholderQR<Matrix> qr(moved.middleCols<3>(3 * i));
    Matrix thin = qr.householderQ() * Matrix::Identity(r, 3);
    for (Eigen::Index c = 0; c < 3; ++c) {
      if (qr.matrixQR()(c, c) < 0.0) thin.col(c) = -thin.col(c);
    }
    moved.middleCols<3>(3 * i) = thin;
  }
  return moved;
}

// Xi Lambda, block by block.
Matrix timesBlocks(const Matrix& Xi, const std::vector<Eigen::Matrix3d>& Lambda) {
  Matrix product(Xi.rows(), Xi.cols());
  for (Eigen::Index i = 0; i < blockCount(Xi); ++i) {
    product.middleCols<3>(3 * i) = Xi.middleCols<3>(3 * i) * Lambda[static_cast<std::size_t>(i)];
  }
  return product;
}

// f and its derivatives at one point Y.
struct Point {
  Matrix Y;
  Matrix YQ;
  double cost = 0.0;
  std::vector<Eigen::Matrix3d> Lambda;
  Matrix gradient;  // 2 (Y Q - Y Lambda), tangent
};

Point pointAt(const RotationProblem& problem, Matrix Y) {
  Point point;
  point.YQ = problem.times(Y);
  point.cost = inner(point.YQ, Y);
  point.Lambda.resize(static_cast<std::size_t>(blockCount(Y)));
  for (Eigen::Index i = 0; i < blockCount(Y); ++i) {
    point.Lambda[static_cast<std::size_t>(i)] = symmetricPart(
        Eigen::Matrix3d(Y.middleCols<3>(3 * i).transpose() * point.YQ.middleCols<3>(3 * i)));
  }
  point.gradient = project(Y, 2.0 * (point.YQ - timesBlocks(Y, point.Lambda)));
  point.Y = std::move(Y);
  return point;
}

// Hess f(Y)[Xi] = 2 Proj(Xi Q - Xi Lambda) (the embedded Stiefel metric).
Matrix hessian(const RotationProblem& problem, const Point& point, const Matrix& Xi) {
  return project(point.Y, 2.0 * (problem.times(Xi) - timesBlocks(Xi, point.Lambda)));
}

// Steihaug-Toint truncated CG on the model <g, eta> + <eta, H eta> / 2 within radius, in the
// norm of the preconditioner P (Proj of the problem's, SPD on the tangent space): the radius
// bounds <eta, P^-1 eta> (Absil et al. 2007, Algorithm 3; Conn, Gould and Toint, sec. 7.5).
struct Step {
  Matrix eta;
  Matrix H_eta;
  double norm = 0.0;  // sqrt(<eta, P^-1 eta>)
};
Step truncatedCg(const RotationProblem& problem, const Point& point, double radius) {
  const double gradient_norm = std::sqrt(inner(point.gradient, point.gradient));
  Step step{Matrix::Zero(point.Y.rows(), point.Y.cols()),
            Matrix::Zero(point.Y.rows(), point.Y.cols())};
  Matrix residual = point.gradient;
  Matrix preconditioned = project(point.Y, problem.precondition(residual));
  Matrix direction = -preconditioned;
  double residual_z = inner(residual, preconditioned);
  // <eta, P^-1 eta>, <eta, P^-1 d>, <d, P^-1 d>, kept by recurrence.
  double e_Pe = 0.0, e_Pd = 0.0, d_Pd = residual_z;
  const double target = gradient_norm * std::min(gradient_norm, 0.1);  // superlinear
  for (int k = 0; k < kMaxInnerIterations; ++k) {
    const Matrix H_direction = hessian(problem, point, direction);
    const double curvature = inner(direction, H_direction);
    const double alpha = residual_z / curvature;
    const double e_Pe_next = e_Pe + 2.0 * alpha * e_Pd + alpha * alpha * d_Pd;
    if (!(curvature > 0.0) || e_Pe_next >= radius * radius) {
      // To the boundary along the direction: |eta + tau d|_P = radius, tau >= 0.
      const double tau =
          (-e_Pd + std::sqrt(std::max(e_Pd * e_Pd + d_Pd * (radius * radius - e_Pe), 0.0))) / d_Pd;
      step.eta += tau * direction;
      step.H_eta += tau * H_direction;
      step.norm = radius;
      return step;
    }
    e_Pe = e_Pe_next;
    step.eta += alpha * direction;
    step.H_eta += alpha * H_direction;
    step.norm = std::sqrt(e_Pe);
    residual += alpha * H_direction;
    if (std::sqrt(inner(residual, residual)) <= target) return step;
    preconditioned = project(point.Y, problem.precondition(residual));
    const double next_z = inner(residual, preconditioned);
    const double beta = next_z / residual_z;
    residual_z = next_z;
    direction = -preconditioned + beta * direction;
    e_Pd = beta * (e_Pd + alpha * d_Pd);
    d_Pd = residual_z + beta * beta * d_Pd;
  }
  return step;
}

// The trust region from Y at its rank until the gradient's norm is below the tolerance.
Point optimize(const RotationProblem& problem, Matrix Y, const StaircaseSettings& settings,
               int& iterations, bool& stationary) {
  Point point = pointAt(problem, std::move(Y));
  double radius = kInitialRadius;
  const double max_radius = 10.0 * std::sqrt(static_cast<double>(point.Y.cols()));
  const double resolution = 64.0 * std::numeric_limits<double>::epsilon();
  stationary = false;
  for (int k = 0; k < settings.max_iterations; ++k, ++iterations) {
    if (std::sqrt(inner(point.gradient, point.gradient)) <= settings.gradient_tolerance) {
      stationary = true;
      break;
    }
    const Step step = truncatedCg(problem, point, radius);
    const double predicted = -(inner(point.gradient, step.eta) + 0.5 * inner(step.eta, step.H_eta));
    Point candidate = pointAt(problem, retract(point.Y, step.eta));
    const double actual = point.cost - candidate.cost;
    const double floor =
        std::max(resolution * std::max(std::abs(point.cost), 1.0), settings.cost_resolution);
    // Below the cost's resolution the ratio is noise: a step that does not raise it is taken.
    const double ratio = predicted <= floor ? (actual >= -floor ? 1.0 : 0.0) : actual / predicted;
    const double step_norm = step.norm;
    if (ratio < 0.25) {
      radius *= 0.25;
    } else if (ratio > 0.75 && step_norm >= 0.99 * radius) {
      radius = std::min(2.0 * radius, max_radius);
    }
    if (ratio > 0.1) point = std::move(candidate);
    if (radius < 1e-14) break;
  }
  return point;
}

Eigen::Matrix3d nearestRotation(const Eigen::Matrix3d& A) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(A, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0.0 ? -1.0 : 1.0;
  return svd.matrixU() * D * svd.matrixV().transpose();
}

}  // namespace

std::vector<Eigen::Matrix3d> multiplierBlocks(const RotationProblem& problem,
                                              const Eigen::MatrixXd& Y) {
  return pointAt(problem, Y).Lambda;
}

Eigen::MatrixXd chordalRotations(const RotationProblem& problem) {
  Matrix R = problem.chordalSolution();
  for (Eigen::Index i = 1; i < problem.poseCount(); ++i) {
    const Eigen::Matrix3d block = R.middleCols<3>(3 * i);
    R.middleCols<3>(3 * i) =
        block.allFinite() ? nearestRotation(block) : Eigen::Matrix3d::Identity();
  }
  return R;
}

StaircaseSolution riemannianStaircase(const RotationProblem& problem,
                                      const Eigen::MatrixXd& R_start,
                                      const StaircaseSettings& settings) {
  const Eigen::Index n = problem.poseCount();
  StaircaseSolution solution;
  Matrix Y = Matrix::Zero(settings.initial_rank, 3 * n);
  Y.topRows<3>() = R_start;
  for (int rank = settings.initial_rank; rank <= settings.max_rank; ++rank) {
    bool stationary = false;
    Point point = optimize(problem, std::move(Y), settings, solution.iterations, stationary);
    const double tolerance =
        settings.eigenvalue_tolerance + settings.eigenvalue_tolerance_per_cost * point.cost;
    const MultiplierTest test = problem.testMultipliers(point.Lambda, tolerance);
    solution.Y = point.Y;
    solution.Lambda = point.Lambda;
    solution.min_eigenvalue = test.min_eigenvalue;
    solution.rank = rank;
    solution.converged = stationary && test.positive_semidefinite;
    if (solution.converged || rank == settings.max_rank || test.direction.size() == 0) break;
    // Escape the saddle along the eigenvector of the most negative eigenvalue, in a new row
    // (tangent at [Y; 0]), halving the step until the cost decreases (SE-Sync sec. 4.1.2).
    Matrix Y_up = Matrix::Zero(rank + 1, 3 * n);
    Y_up.topRows(rank) = point.Y;
    Matrix direction = Matrix::Zero(rank + 1, 3 * n);
    direction.row(rank) = test.direction.transpose();
    double alpha = std::sqrt(static_cast<double>(n));
    Y = Y_up;
    for (int halving = 0; halving < kEscapeHalvings; ++halving, alpha *= 0.5) {
      const Matrix trial = retract(Y_up, alpha * direction);
      if (inner(problem.times(trial), trial) < point.cost) {
        Y = trial;
        break;
      }
    }
  }
  return solution;
}

Eigen::MatrixXd roundToRotations(const Eigen::MatrixXd& Y) {
  const Eigen::Index n = Y.cols() / 3;
  const Eigen::SelfAdjointEigenSolver<Matrix> eigen(Y * Y.transpose());
  // The eigenvectors of the three largest eigenvalues (the last three, ascending).
  Matrix R = eigen.eigenvectors().rightCols<3>().rowwise().reverse().transpose() * Y;
  Eigen::Index positive = 0;
  for (Eigen::Index i = 0; i < n; ++i) positive += R.middleCols<3>(3 * i).determinant() > 0.0;
  if (2 * positive < n) R.row(2) = -R.row(2);
  for (Eigen::Index i = 0; i < n; ++i) {
    R.middleCols<3>(3 * i) = nearestRotation(R.middleCols<3>(3 * i));
  }
  const Eigen::Matrix3d to_first = R.leftCols<3>().transpose();
  return to_first * R;
}

Eigen::MatrixXd refineRotations(const RotationProblem& problem, const Eigen::MatrixXd& R,
                                const StaircaseSettings& settings, int& iterations) {
  bool stationary = false;
  Matrix refined = optimize(problem, R, settings, iterations, stationary).Y;
  // The retraction keeps each block's handedness for steps below a half turn; a block that
  // left SO(3) anyway, or a refinement that did not lower the cost, is not used.
  for (Eigen::Index i = 0; i < refined.cols() / 3; ++i) {
    if (refined.middleCols<3>(3 * i).determinant() < 0.0) return R;
  }
  if (inner(problem.times(refined), refined) > inner(problem.times(R), R)) return R;
  const Eigen::Matrix3d to_first = refined.leftCols<3>().transpose();
  return to_first * refined;
}

}  // namespace certreg
