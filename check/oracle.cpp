#include "oracle.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <Eigen/QR>
#include <algorithm>

#include "certreg/so3.hpp"
#include "certreg/tools/synthetic.hpp"

namespace certreg::oracle {

namespace {

// Rows P with P^T P = C (the weighted metric), so the cost is sum ||P e||^2.
Eigen::MatrixXd metricRoot(const Correspondence& c) {
  const Eigen::Matrix3d C = metricMatrix(c);
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(C);
  Eigen::MatrixXd P(3, 3);
  for (int k = 0; k < 3; ++k) {
    P.row(k) =
        std::sqrt(std::max(0.0, eigen.eigenvalues()(k))) * eigen.eigenvectors().col(k).transpose();
  }
  return P;
}

}  // namespace

double directCost(const std::vector<Correspondence>& correspondences, const Eigen::Matrix3d& R,
                  const Eigen::Vector3d& t) {
  double cost = 0.0;
  for (const Correspondence& c : correspondences) cost += squaredDistance(c, R, t);
  return cost;
}

std::vector<LocalMinimum> multiStartLocalSearch(const std::vector<Correspondence>& correspondences,
                                                int starts, std::mt19937_64& rng) {
  std::vector<Eigen::MatrixXd> roots;
  roots.reserve(correspondences.size());
  for (const Correspondence& c : correspondences) roots.push_back(metricRoot(c));
  auto bestTranslation = [&](const Eigen::Matrix3d& R) {
    Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
    Eigen::Vector3d rhs = Eigen::Vector3d::Zero();
    for (std::size_t i = 0; i < correspondences.size(); ++i) {
      const Eigen::Matrix3d C = roots[i].transpose() * roots[i];
      A += C;
      rhs += C * (correspondences[i].target_point - R * correspondences[i].source_point);
    }
    return Eigen::Vector3d(A.completeOrthogonalDecomposition().solve(rhs));
  };

  std::vector<LocalMinimum> minima;
  for (int start = 0; start < starts; ++start) {
    Eigen::Matrix3d R = randomRotation(rng);
    Eigen::Vector3d t = bestTranslation(R);
    double cost = directCost(correspondences, R, t);
    double damping = 1e-3;
    for (int iteration = 0; iteration < 200; ++iteration) {
      // Left perturbation R <- exp([w]x) R, t <- t + dt: d(R x + t)/d(w, dt) = [-[R x]x, I].
      Eigen::Matrix<double, 6, 6> JtJ = Eigen::Matrix<double, 6, 6>::Zero();
      Eigen::Matrix<double, 6, 1> Jtr = Eigen::Matrix<double, 6, 1>::Zero();
      for (std::size_t i = 0; i < correspondences.size(); ++i) {
        const Eigen::Vector3d Rx = R * correspondences[i].source_point;
        const Eigen::Vector3d e = Rx + t - correspondences[i].target_point;
        Eigen::Matrix<double, 3, 6> J;
        J << -skew(Rx), Eigen::Matrix3d::Identity();
        const Eigen::MatrixXd PJ = roots[i] * J;
        JtJ += PJ.transpose() * PJ;
        Jtr += PJ.transpose() * (roots[i] * e);
      }
      Eigen::Matrix<double, 6, 6> A = JtJ;
      A.diagonal() += damping * (JtJ.diagonal().array() + 1e-12).matrix();
      const Eigen::Matrix<double, 6, 1> step = -A.ldlt().solve(Jtr);
      const Eigen::Matrix3d R_new = expSO3(step.head<3>()) * R;
      const Eigen::Vector3d t_new = t + step.tail<3>();
      const double cost_new = directCost(correspondences, R_new, t_new);
      if (cost_new < cost) {
        const bool converged = cost - cost_new <= 1e-15 * cost;
        R = projectToSO3(R_new);
        t = t_new;
        cost = cost_new;
        damping = std::max(damping / 10.0, 1e-12);
        if (converged) break;
      } else {
        damping *= 10.0;
        if (damping > 1e12) break;
      }
    }
    minima.push_back({R, t, cost});
  }
  std::sort(minima.begin(), minima.end(),
            [](const LocalMinimum& a, const LocalMinimum& b) { return a.cost < b.cost; });
  return minima;
}

}  // namespace certreg::oracle
