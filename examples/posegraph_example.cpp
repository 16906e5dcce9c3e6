// A certified pose graph: 40 poses on a circle, measured exactly, solved on the sparse path
// (CHOLMOD) and recovered.
#include <Eigen/Geometry>
#include <certreg/posegraph/pose_graph_solver.hpp>
#include <cmath>
#include <iostream>

int main() {
  constexpr std::size_t kPoses = 40;
  std::vector<certreg::Pose> truth(kPoses);
  for (std::size_t k = 0; k < kPoses; ++k) {
    const double angle = 2.0 * M_PI * static_cast<double>(k) / kPoses;
    truth[k].R = Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    truth[k].t = Eigen::Vector3d(5.0 * std::sin(angle), 5.0 - 5.0 * std::cos(angle), 0.0);
  }
  certreg::PoseGraph graph;
  graph.pose_count = kPoses;
  for (std::size_t k = 0; k < kPoses; ++k) {
    certreg::PoseGraphEdge edge;
    edge.i = k;
    edge.j = (k + 1) % kPoses;
    edge.R_ij = truth[edge.i].R.transpose() * truth[edge.j].R;
    edge.t_ij = truth[edge.i].R.transpose() * (truth[edge.j].t - truth[edge.i].t);
    graph.edges.push_back(edge);
  }
  const certreg::PoseGraphResult result = certreg::solvePoseGraph(graph);
  double error = 0.0;
  for (std::size_t k = 0; k < kPoses; ++k) {
    error = std::max(error, (result.poses[k].t - truth[k].t).norm());
  }
  std::cout << "pose graph: " << certreg::toString(result.status) << ", cost " << result.cost
            << ", largest translation error " << error << "\n";
  return result.certified() && error < 1e-6 ? 0 : 1;
}
