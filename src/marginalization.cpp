// The translation marginalised out of the form (Lemma 1, eq. 10), and the optimal translation of
// a rotation.

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include "certreg/quadratic_form.hpp"
#include "form_internals.hpp"

namespace certreg {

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
  marginal.M_tt_eigenvalues = eigenvalues;
  marginal.translation_observable =
      eigenvalues(2) > 0.0 && eigenvalues(0) > tolerance * eigenvalues(2);
  if (!marginal.translation_observable) {
    // The eigenvectors only here, for the minimum-norm solve.
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(marginal.M_tt);
    for (int k = 0; k < 3; ++k) {
      if (!(eigen.eigenvalues()(k) > tolerance * eigen.eigenvalues()(2))) continue;
      const Eigen::Vector3d v = eigen.eigenvectors().col(k);
      marginal.M_tt_pseudo_inverse += (v / eigen.eigenvalues()(k)) * v.transpose();
    }
    return marginal;
  }
  // Q = M_rr - M_rt M_tt^-1 M_tr (eq. 10), with X = M_tt^-1 M_tr refined once from a long
  // double residual (so that its error does not grow with cond(M_tt)), symmetrised.
  const Eigen::LLT<Eigen::Matrix3d> llt(marginal.M_tt);
  Eigen::Matrix<double, 3, 10> X = llt.solve(marginal.M_tr);
  const Eigen::Matrix<double, 3, 10> residual =
      (marginal.M_tr.cast<long double>() -
       marginal.M_tt.cast<long double>().lazyProduct(X.cast<long double>()))
          .cast<double>();
  X += llt.solve(residual);
  const Eigen::Matrix<long double, 10, 10> Q =
      M_rr.cast<long double>() -
      marginal.M_tr.cast<long double>().transpose().lazyProduct(X.cast<long double>());
  marginal.Q = (0.5L * (Q + Q.transpose())).cast<double>();
  marginal.X = X;
  return marginal;
}

Eigen::Vector3d optimalTranslation(const QuadraticForm& form, const MarginalForm& marginal,
                                   const Eigen::Matrix3d& R) {
  const Eigen::Vector3d rhs = -marginal.M_tr * homogeneousRotation(R);
  // Minimum-norm where M_tt is (nearly) singular: the pose is then one of many.
  const Eigen::Vector3d t_centred = marginal.translation_observable
                                        ? Eigen::Vector3d(marginal.M_tt.llt().solve(rhs))
                                        : Eigen::Vector3d(marginal.M_tt_pseudo_inverse * rhs);
  return t_centred - R * form.source_centre + form.target_centre;
}

}  // namespace certreg
