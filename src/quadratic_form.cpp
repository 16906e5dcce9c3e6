#include "certreg/quadratic_form.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <cmath>
#include <limits>

namespace certreg {

Vector10d homogeneousRotation(const Eigen::Matrix3d& R) {
  Vector10d r;
  r.head<9>() = Eigen::Map<const Eigen::Matrix<double, 9, 1>>(R.data());
  r(9) = 1.0;
  return r;
}

double QuadraticForm::cost(const Eigen::Matrix3d& R, const Eigen::Vector3d& t) const {
  Eigen::Matrix<double, 13, 1> tau;
  tau.head<9>() = Eigen::Map<const Eigen::Matrix<double, 9, 1>>(R.data());
  tau.segment<3>(9) = t + R * source_centroid - target_centroid;
  tau(12) = 1.0;
  return tau.dot(M * tau);
}

QuadraticFormAccumulator::QuadraticFormAccumulator(const Eigen::Vector3d& source_centroid,
                                                   const Eigen::Vector3d& target_centroid)
    : source_centroid_(source_centroid), target_centroid_(target_centroid) {}

void QuadraticFormAccumulator::addRankOne(const Eigen::Vector3d& x, const Eigen::Vector3d& y,
                                          const Eigen::Vector3d& c, double sqrt_weight) {
  // One row of N_i premultiplied by c^T: c^T (R x + t - y) = u^T tau~ (eqs. 6 and 8).
  const Eigen::Vector3d wc = sqrt_weight * c;
  auto u = batch_.col(batch_size_);
  u.segment<3>(0) = x(0) * wc;
  u.segment<3>(3) = x(1) * wc;
  u.segment<3>(6) = x(2) * wc;
  u.segment<3>(9) = wc;
  u(12) = -wc.dot(y);
  if (++batch_size_ == kBatch) flush();
}

void QuadraticFormAccumulator::flush() {
  if (batch_size_ == 0) return;
  rank_one_sum_.selfadjointView<Eigen::Lower>().rankUpdate(batch_.leftCols(batch_size_));
  batch_size_ = 0;
}

void QuadraticFormAccumulator::addPointToPoint(const Eigen::Vector3d& x, const Eigen::Vector3d& y,
                                               double weight) {
  Eigen::Vector4d a;
  a << x - source_centroid_, 1.0;
  const Eigen::Vector3d yc = y - target_centroid_;
  point_xx_.noalias() += weight * a * a.transpose();
  point_xy_.noalias() += weight * a * yc.transpose();
  point_yy_ += weight * yc.squaredNorm();
  effective_count_ += weight > 0.0 ? 3 : 0;
}

void QuadraticFormAccumulator::addPointToLine(const Eigen::Vector3d& x, const Eigen::Vector3d& y,
                                              const Eigen::Vector3d& unit_direction,
                                              double weight) {
  // I - d d^T = e1 e1^T + e2 e2^T for an orthonormal basis {e1, e2} of the plane normal to d.
  const Eigen::Vector3d e1 = unit_direction.unitOrthogonal();
  const Eigen::Vector3d e2 = unit_direction.cross(e1);
  const double sqrt_weight = std::sqrt(weight);
  const Eigen::Vector3d xc = x - source_centroid_;
  const Eigen::Vector3d yc = y - target_centroid_;
  addRankOne(xc, yc, e1, sqrt_weight);
  addRankOne(xc, yc, e2, sqrt_weight);
  effective_count_ += weight > 0.0 ? 2 : 0;
}

void QuadraticFormAccumulator::addPointToPlane(const Eigen::Vector3d& x, const Eigen::Vector3d& y,
                                               const Eigen::Vector3d& unit_normal, double weight) {
  addRankOne(x - source_centroid_, y - target_centroid_, unit_normal, std::sqrt(weight));
  effective_count_ += weight > 0.0 ? 1 : 0;
}

void QuadraticFormAccumulator::addWithInformation(const Eigen::Vector3d& x,
                                                  const Eigen::Vector3d& y,
                                                  const Eigen::Matrix3d& information,
                                                  double weight) {
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(information);
  const double largest = eigen.eigenvalues()(2);
  const Eigen::Vector3d xc = x - source_centroid_;
  const Eigen::Vector3d yc = y - target_centroid_;
  for (int k = 0; k < 3; ++k) {
    const double lambda = eigen.eigenvalues()(k);
    if (!(lambda > 0.0)) continue;
    addRankOne(xc, yc, eigen.eigenvectors().col(k), std::sqrt(weight * lambda));
    effective_count_ += (weight > 0.0 && lambda > 1e-12 * largest) ? 1 : 0;
  }
}

void QuadraticFormAccumulator::add(const Correspondence& c) {
  if (c.information) {
    addWithInformation(c.source_point, c.target_point, *c.information, c.weight);
    return;
  }
  switch (c.type) {
    case PrimitiveType::kPoint:
      addPointToPoint(c.source_point, c.target_point, c.weight);
      break;
    case PrimitiveType::kLine:
      addPointToLine(c.source_point, c.target_point, c.target_direction.normalized(), c.weight);
      break;
    case PrimitiveType::kPlane:
      addPointToPlane(c.source_point, c.target_point, c.target_direction.normalized(), c.weight);
      break;
  }
}

QuadraticForm QuadraticFormAccumulator::form() {
  flush();
  QuadraticForm result;
  result.M = rank_one_sum_.selfadjointView<Eigen::Lower>();
  // Points: (x~ x~^T) kron I3 in the [vec(R); t] block, -(x~ kron y) in the last column.
  for (int p = 0; p < 4; ++p) {
    for (int q = 0; q < 4; ++q) {
      result.M.block<3, 3>(3 * p, 3 * q).diagonal().array() += point_xx_(p, q);
    }
    for (int i = 0; i < 3; ++i) {
      result.M(3 * p + i, 12) -= point_xy_(p, i);
      result.M(12, 3 * p + i) -= point_xy_(p, i);
    }
  }
  result.M(12, 12) += point_yy_;
  result.source_centroid = source_centroid_;
  result.target_centroid = target_centroid_;
  result.effective_count = effective_count_;
  return result;
}

void centroids(const std::vector<Correspondence>& correspondences, Eigen::Vector3d& source_centroid,
               Eigen::Vector3d& target_centroid) {
  // Running means: no intermediate sum can overflow.
  source_centroid.setZero();
  target_centroid.setZero();
  double count = 0.0;
  for (const Correspondence& c : correspondences) {
    count += 1.0;
    source_centroid += (c.source_point - source_centroid) / count;
    target_centroid += (c.target_point - target_centroid) / count;
  }
}

QuadraticForm buildQuadraticForm(const std::vector<Correspondence>& correspondences) {
  Eigen::Vector3d source_centroid;
  Eigen::Vector3d target_centroid;
  centroids(correspondences, source_centroid, target_centroid);
  QuadraticFormAccumulator accumulator(source_centroid, target_centroid);
  for (const Correspondence& c : correspondences) accumulator.add(c);
  return accumulator.form();
}

namespace {

// Indices of r~ = [vec(R); 1] inside tau~ = [vec(R); t; 1].
constexpr int kRotationIndex[10] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 12};

}  // namespace

MarginalForm marginalizeTranslation(const QuadraticForm& form, double tolerance) {
  MarginalForm marginal;
  Matrix10d M_rr;
  for (int i = 0; i < 10; ++i) {
    for (int j = 0; j < 10; ++j) M_rr(i, j) = form.M(kRotationIndex[i], kRotationIndex[j]);
    marginal.M_tr.col(i) = form.M.block<3, 1>(9, kRotationIndex[i]);
  }
  marginal.M_tt = form.M.block<3, 3>(9, 9);
  const Eigen::Vector3d eigenvalues =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(marginal.M_tt, Eigen::EigenvaluesOnly)
          .eigenvalues();
  marginal.translation_observable =
      eigenvalues(2) > 0.0 && eigenvalues(0) > tolerance * eigenvalues(2);
  if (!marginal.translation_observable) return marginal;
  // Q = M_rr - M_rt M_tt^-1 M_tr (eq. 10), with X = M_tt^-1 M_tr refined once from a long
  // double residual (so that its error does not grow with cond(M_tt)), symmetrised.
  const Eigen::LLT<Eigen::Matrix3d> llt(marginal.M_tt);
  Eigen::Matrix<double, 3, 10> X = llt.solve(marginal.M_tr);
  const Eigen::Matrix<double, 3, 10> residual =
      (marginal.M_tr.cast<long double>() -
       marginal.M_tt.cast<long double>() * X.cast<long double>())
          .cast<double>();
  X += llt.solve(residual);
  const Eigen::Matrix<long double, 10, 10> Q =
      M_rr.cast<long double>() -
      marginal.M_tr.cast<long double>().transpose() * X.cast<long double>();
  marginal.Q = (0.5L * (Q + Q.transpose())).cast<double>();
  // First order in the entries' rounding: dQ = dM_rr - dM_rt X - X^T dM_tr + X^T dM_tt X, each
  // dM about eps times its block (4 eps, with the summation). An estimate, not a worst-case
  // bound: forms with weights spread over 12 orders of magnitude can exceed it
  // (docs/reliability.md); `certreg soak` checks certificates independently of it.
  const double norm_X = X.norm();
  marginal.rounding =
      4.0 * 4.0 * std::numeric_limits<double>::epsilon() *
      (M_rr.norm() + 2.0 * marginal.M_tr.norm() * norm_X + marginal.M_tt.norm() * norm_X * norm_X);
  return marginal;
}

Eigen::Vector3d optimalTranslation(const QuadraticForm& form, const MarginalForm& marginal,
                                   const Eigen::Matrix3d& R) {
  const Eigen::Vector3d rhs = -marginal.M_tr * homogeneousRotation(R);
  // Minimum-norm solution when M_tt is singular: the pose is then one of many.
  const Eigen::Vector3d t_centred =
      marginal.translation_observable
          ? Eigen::Vector3d(marginal.M_tt.llt().solve(rhs))
          : Eigen::Vector3d(marginal.M_tt.completeOrthogonalDecomposition().solve(rhs));
  return t_centred - R * form.source_centroid + form.target_centroid;
}

}  // namespace certreg
