#include "certreg/posegraph/pairwise_edges.hpp"

namespace certreg {

Eigen::Matrix4d pairwiseWeightMatrix(const QuadraticForm& form) {
  // tau~'s first 12 entries are J z + b for z = [vec(R); t]: t' = t + R c_s - c_t, and
  // R c_s = (c_s^T kron I_3) vec(R).
  Eigen::Matrix<double, 12, 12> J = Eigen::Matrix<double, 12, 12>::Identity();
  for (int k = 0; k < 3; ++k) {
    J.block<3, 3>(9, 3 * k) = form.source_centre(k) * Eigen::Matrix3d::Identity();
  }
  const Eigen::Matrix<double, 12, 12> H = J.transpose() * form.M.topLeftCorner<12, 12>() * J;
  Eigen::Matrix4d omega;
  for (int c = 0; c < 4; ++c) {
    for (int d = 0; d < 4; ++d) {
      omega(c, d) = (H(3 * c, 3 * d) + H(3 * c + 1, 3 * d + 1) + H(3 * c + 2, 3 * d + 2)) / 3.0;
    }
  }
  return 0.5 * (omega + omega.transpose());
}

PoseGraphEdge pairwiseEdge(std::size_t target, std::size_t source, const RegistrationResult& result,
                           const QuadraticForm& form) {
  PoseGraphEdge edge;
  edge.i = target;
  edge.j = source;
  edge.R_ij = result.R_target_source;
  edge.t_ij = result.t_target_source;
  edge.weight_matrix = pairwiseWeightMatrix(form);
  return edge;
}

}  // namespace certreg
