#include "translation_elimination.hpp"

#include <Eigen/Cholesky>

namespace certreg {

RotationForm eliminateTranslations(const Eigen::SparseMatrix<double>& M, Eigen::Index pose_count) {
  const Eigen::Index n = pose_count;
  const Eigen::MatrixXd dense(M);
  const Eigen::MatrixXd M_tt = dense.block(1, 1, n - 1, n - 1);
  const Eigen::MatrixXd M_tR = dense.block(1, n, n - 1, 3 * n);
  RotationForm form;
  const Eigen::LLT<Eigen::MatrixXd> llt(M_tt);
  if (llt.info() != Eigen::Success) return form;
  form.translation_map = llt.solve(M_tR);
  form.Q = dense.bottomRightCorner(3 * n, 3 * n) - M_tR.transpose() * form.translation_map;
  form.Q = 0.5 * (form.Q + form.Q.transpose()).eval();
  form.valid = form.Q.allFinite();
  return form;
}

std::vector<Pose> posesOf(const RotationForm& form, const Eigen::MatrixXd& R) {
  const Eigen::Index n = R.cols() / 3;
  std::vector<Pose> poses(static_cast<std::size_t>(n));
  const Eigen::MatrixXd translations = -form.translation_map * R.transpose();  // (n - 1) x 3
  for (Eigen::Index k = 0; k < n; ++k) {
    Pose& pose = poses[static_cast<std::size_t>(k)];
    pose.R = R.middleCols<3>(3 * k);
    if (k > 0) pose.t = translations.row(k - 1).transpose();
  }
  return poses;
}

}  // namespace certreg
