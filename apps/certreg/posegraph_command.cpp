#include <Eigen/Geometry>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "certificate_json.hpp"
#include "certreg/posegraph/g2o_file.hpp"
#include "certreg/posegraph/pose_graph_solver.hpp"
#include "commands.hpp"

namespace certreg::app {

namespace {

struct PoseGraphOptions {
  std::string file;
  std::string output;
  bool json = false;
};

nlohmann::json poseJson(std::size_t id, const Pose& pose) {
  const Eigen::Quaterniond q(pose.R);
  return {
      {"id", id}, {"t", {pose.t.x(), pose.t.y(), pose.t.z()}}, {"q", {q.x(), q.y(), q.z(), q.w()}}};
}

nlohmann::json resultJson(const std::string& path, const PoseGraph& graph,
                          const PoseGraphResult& result) {
  nlohmann::json out = {{"file", printable(path)},
                        {"status", toString(result.status)},
                        {"pose_count", graph.pose_count},
                        {"edge_count", graph.edges.size()}};
  if (result.status == PoseGraphStatus::kInvalidInput) {
    out["error"] = printable(result.reason);
    return out;
  }
  out["cost"] = result.cost;
  out["lower_bound"] = result.lower_bound;
  out["absolute_gap"] = result.absolute_gap;
  out["relative_gap"] = result.relative_gap;
  out["min_eigenvalue"] = result.min_eigenvalue;
  out["rank"] = result.rank;
  out["iterations"] = result.iterations;
  out["time_ms"] = result.solve_time_us / 1000.0;
  if (!result.reason.empty()) out["reason"] = result.reason;
  nlohmann::json poses = nlohmann::json::array();
  for (std::size_t k = 0; k < result.poses.size(); ++k) {
    poses.push_back(poseJson(k, result.poses[k]));
  }
  out["poses"] = std::move(poses);
  // Each edge's share of the cost, to find the measurements the optimum disagrees with.
  nlohmann::json edges = nlohmann::json::array();
  for (const PoseGraphEdge& edge : graph.edges) {
    edges.push_back({{"i", edge.i}, {"j", edge.j}, {"cost", edgeCost(edge, result.poses)}});
  }
  out["edges"] = std::move(edges);
  return out;
}

int runPoseGraph(const PoseGraphOptions& options) {
  const G2oFile file = readG2oFile(options.file);
  if (!file.ok()) {
    std::cerr << printable(describeError(options.file, file)) << "\n";
    return 2;
  }
  const PoseGraphResult result = solvePoseGraph(file.graph);
  if (result.status == PoseGraphStatus::kInvalidInput) {
    std::cerr << printable(options.file + ": " + result.reason) << "\n";
  }
  if (options.json) {
    std::cout << jsonLine(resultJson(options.file, file.graph, result)) << "\n";
  } else if (result.status != PoseGraphStatus::kInvalidInput) {
    const auto precision = std::cout.precision(10);
    std::cout << printable(options.file) << ": " << toString(result.status);
    if (!result.reason.empty()) std::cout << " (" << result.reason << ")";
    std::cout << "\n  " << file.graph.pose_count << " poses, " << file.graph.edges.size()
              << " edges\n  cost " << result.cost << ", lower bound " << result.lower_bound
              << ", relative gap " << std::setprecision(3) << result.relative_gap << "\n  rank "
              << result.rank << ", " << result.iterations << " iterations, " << std::setprecision(4)
              << result.solve_time_us / 1000.0 << " ms\n";
    std::cout.precision(precision);
  }
  if (result.status == PoseGraphStatus::kInvalidInput) return 2;
  if (!options.output.empty()) {
    std::ofstream output(options.output);
    if (!output) {
      std::cerr << printable(options.output) << ": cannot write file\n";
      return 2;
    }
    writeG2o(output, file, result.poses);
  }
  return 0;
}

}  // namespace

Command addPoseGraphCommand(CLI::App& app) {
  auto options = std::make_shared<PoseGraphOptions>();
  CLI::App* command = app.add_subcommand(
      "posegraph", "Solve a 3D pose graph (g2o) with a certificate of global optimality");
  command->add_option("file", options->file, "g2o file (VERTEX_SE3:QUAT, EDGE_SE3:QUAT)")
      ->required();
  command->add_flag("--json", options->json,
                    "One JSON object: status, cost, lower_bound, relative_gap, poses, edges, "
                    "time_ms");
  command->add_option("-o,--output", options->output,
                      "Write the optimal poses as a g2o file (the edges as read)");
  return {command, [options] { return runPoseGraph(*options); }};
}

}  // namespace certreg::app
