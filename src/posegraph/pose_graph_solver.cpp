#include "certreg/posegraph/pose_graph_solver.hpp"

#include <chrono>
#include <cmath>
#include <limits>
#include <memory>

#include "data_matrix.hpp"
#include "pose_graph_bound.hpp"
#include "rotation_problem.hpp"
#include "staircase.hpp"

namespace certreg {

namespace {

// The cost's resolution relative to the form's scale (staircase.hpp).
constexpr double kCostResolution = 1e3 * std::numeric_limits<double>::epsilon();
// The proof's first shift, at least this fraction of the staircase's eigenvalue tolerance.
constexpr long double kLeastShiftFraction = 1e-3L;

}  // namespace

const char* toString(PoseGraphStatus status) {
  switch (status) {
    case PoseGraphStatus::kCertified:
      return "certified";
    case PoseGraphStatus::kNotCertified:
      return "not_certified";
    case PoseGraphStatus::kInvalidInput:
      return "invalid_input";
  }
  return "invalid_input";
}

PoseGraphResult solvePoseGraph(const PoseGraph& graph, const PoseGraphSettings& settings) {
  const auto start = std::chrono::steady_clock::now();
  PoseGraphResult result;
  auto finish = [&](PoseGraphStatus status, std::string reason) {
    result.status = status;
    result.reason = std::move(reason);
    result.solve_time_us =
        std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start).count();
    return result;
  };
  if (std::string error = poseGraphError(graph); !error.empty()) {
    return finish(PoseGraphStatus::kInvalidInput, std::move(error));
  }
  const Eigen::Index n = static_cast<Eigen::Index>(graph.pose_count);
  if (n == 1) {  // nothing to solve: the pose at the identity, at no cost
    result.poses.assign(1, Pose());
    return finish(PoseGraphStatus::kCertified, "");
  }
  const DataMatrixTerms terms = dataMatrixTerms(graph);
  const bool sparse = graph.pose_count > settings.dense_max_poses;
  const std::unique_ptr<RotationProblem> problem =
      sparse ? sparseRotationProblem(graph, terms.values) : denseRotationProblem(terms.values, n);
  if (!problem) {
    return finish(PoseGraphStatus::kInvalidInput, "translations not determined by the edges");
  }
  const double scale = problem->scale();
  StaircaseSettings staircase;
  staircase.initial_rank = settings.initial_rank;
  staircase.max_rank = settings.max_rank;
  staircase.max_iterations = settings.max_iterations;
  staircase.gradient_tolerance = settings.gradient_tolerance * scale;
  staircase.cost_resolution = kCostResolution * scale;
  // A quarter of the gap the certificate may leave, spread over the 3n columns it shifts.
  const double columns = 3.0 * static_cast<double>(n);
  staircase.eigenvalue_tolerance = 0.25 * settings.certify_absolute_gap * scale / columns;
  staircase.eigenvalue_tolerance_per_cost = 0.25 * settings.certify_relative_gap / columns;
  const StaircaseSolution solution =
      riemannianStaircase(*problem, chordalRotations(*problem), staircase);
  result.rank = solution.rank;
  result.iterations = solution.iterations;
  result.min_eigenvalue = solution.min_eigenvalue;
  int refinement_iterations = 0;
  const Eigen::MatrixXd R =
      refineRotations(*problem, roundToRotations(solution.Y), staircase, refinement_iterations);
  result.iterations += refinement_iterations;
  result.poses = problem->poses(R);
  result.cost = poseGraphCost(graph, result.poses);
  const long double upper = provedPoseGraphCost(graph, result.poses);
  // The shift to try first: -lambda_min, at least a little of what the staircase's test allows
  // (Q - Lambda's null space, the common rotation, needs some for the allowances' share).
  const double tolerance =
      staircase.eigenvalue_tolerance + staircase.eigenvalue_tolerance_per_cost * result.cost;
  const long double lower =
      provedPoseGraphBound(terms, solution.Lambda,
                           std::max(kLeastShiftFraction * tolerance,
                                    -static_cast<long double>(solution.min_eigenvalue)));
  result.lower_bound = static_cast<double>(lower);
  result.absolute_gap = static_cast<double>(upper - lower);
  result.relative_gap = upper == 0.0L ? 0.0 : static_cast<double>((upper - lower) / upper);
  if (!std::isfinite(static_cast<double>(lower))) {
    return finish(PoseGraphStatus::kNotCertified,
                  solution.converged ? "the lower bound could not be proved"
                                     : "the staircase did not reach a PSD certificate");
  }
  const bool closed =
      result.absolute_gap <= settings.certify_relative_gap * static_cast<double>(upper) ||
      result.absolute_gap <= settings.certify_absolute_gap * scale;
  if (!closed) {
    return finish(PoseGraphStatus::kNotCertified, "the gap to the proved bound is open");
  }
  return finish(PoseGraphStatus::kCertified, "");
}

}  // namespace certreg
