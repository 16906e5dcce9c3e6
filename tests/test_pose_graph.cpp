#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <random>
#include <sstream>

#include "certreg/posegraph/g2o_file.hpp"
#include "certreg/posegraph/pose_graph.hpp"
#include "certreg/tools/synthetic.hpp"

namespace certreg {
namespace {

std::vector<Pose> randomPoses(std::size_t count, std::mt19937_64& rng) {
  std::normal_distribution<double> normal;
  std::vector<Pose> poses(count);
  for (Pose& pose : poses) {
    pose.R = randomRotation(rng);
    pose.t = 5.0 * Eigen::Vector3d(normal(rng), normal(rng), normal(rng));
  }
  return poses;
}

// A chain with loop closures; the measurements of `truth` perturbed by `noise` when not zero.
PoseGraph graphOf(const std::vector<Pose>& truth, double noise, std::mt19937_64& rng) {
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> weight(0.5, 20.0);
  PoseGraph graph;
  graph.pose_count = truth.size();
  auto measure = [&](std::size_t i, std::size_t j) {
    PoseGraphEdge edge;
    edge.i = i;
    edge.j = j;
    edge.R_ij = truth[i].R.transpose() * truth[j].R;
    edge.t_ij = truth[i].R.transpose() * (truth[j].t - truth[i].t);
    if (noise > 0.0) {
      const Eigen::Vector3d w(normal(rng), normal(rng), normal(rng));
      edge.R_ij =
          edge.R_ij * Eigen::AngleAxisd(noise * w.norm(), w.normalized()).toRotationMatrix();
      edge.t_ij += noise * Eigen::Vector3d(normal(rng), normal(rng), normal(rng));
    }
    edge.kappa = weight(rng);
    edge.tau = weight(rng);
    graph.edges.push_back(edge);
  };
  for (std::size_t k = 0; k + 1 < truth.size(); ++k) measure(k, k + 1);
  for (std::size_t k = 0; k + 3 < truth.size(); k += 2) measure(k + 3, k);
  return graph;
}

// tr(X M X^T), X = [t_0 ... t_(n-1) R_0 ... R_(n-1)].
double traceForm(const Eigen::SparseMatrix<double>& M, const std::vector<Pose>& poses) {
  const Eigen::Index n = static_cast<Eigen::Index>(poses.size());
  Eigen::MatrixXd X(3, 4 * n);
  for (Eigen::Index k = 0; k < n; ++k) {
    X.col(k) = poses[static_cast<std::size_t>(k)].t;
    X.middleCols<3>(n + 3 * k) = poses[static_cast<std::size_t>(k)].R;
  }
  return (X * M * X.transpose()).trace();
}

// M symmetric to the bit and PSD within rounding.
void expectSymmetricSemidefinite(const Eigen::SparseMatrix<double>& M) {
  const Eigen::MatrixXd dense = Eigen::MatrixXd(M);
  EXPECT_EQ((dense - dense.transpose()).norm(), 0.0);
  const Eigen::VectorXd eigenvalues =
      Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(dense).eigenvalues();
  EXPECT_GT(eigenvalues(0), -1e-12 * eigenvalues.cwiseAbs().maxCoeff());
}

TEST(PoseGraph, DataMatrixGivesTheCostAndIsSemidefinite) {
  std::mt19937_64 rng(5);
  const std::vector<Pose> truth = randomPoses(7, rng);
  const PoseGraph graph = graphOf(truth, 0.1, rng);
  ASSERT_EQ(poseGraphError(graph), "");
  const Eigen::SparseMatrix<double> M = poseGraphDataMatrix(graph);
  // The cost summed edge by edge at other poses, against the trace form.
  const std::vector<Pose> elsewhere = randomPoses(7, rng);
  const double cost = poseGraphCost(graph, elsewhere);
  EXPECT_GT(cost, 1.0);
  EXPECT_NEAR(traceForm(M, elsewhere), cost, 1e-11 * cost);
  expectSymmetricSemidefinite(M);
  // Noise-free measurements: zero at the truth, and under a common rigid motion of it.
  const PoseGraph exact = graphOf(truth, 0.0, rng);
  const Eigen::Matrix3d R_common = randomRotation(rng);
  const Eigen::Vector3d t_common(1.0, -2.0, 3.0);
  std::vector<Pose> moved = truth;
  for (Pose& pose : moved) {
    pose.R = R_common * pose.R;
    pose.t = R_common * pose.t + t_common;
  }
  EXPECT_NEAR(poseGraphCost(exact, truth), 0.0, 1e-20);
  EXPECT_NEAR(poseGraphCost(exact, moved), 0.0, 1e-20);
  EXPECT_NEAR(traceForm(poseGraphDataMatrix(exact), moved), 0.0, 1e-9);
}

TEST(PoseGraph, PointPairsJoinTheTraceForm) {
  // Point pairs w ||T_i p_i - T_j p_j||^2 with the edges: the trace form still gives the cost
  // summed term by term, PSD, and zero where the points agree.
  std::mt19937_64 rng(8);
  std::normal_distribution<double> normal;
  const std::vector<Pose> truth = randomPoses(6, rng);
  PoseGraph graph = graphOf(truth, 0.1, rng);
  for (std::size_t k = 0; k < 40; ++k) {
    PosePointPair pair;
    pair.i = k % 6;
    pair.j = (k * 7 + 1) % 6 == pair.i ? (pair.i + 1) % 6 : (k * 7 + 1) % 6;
    const Eigen::Vector3d world(normal(rng), normal(rng), normal(rng));
    pair.point_i = truth[pair.i].R.transpose() * (world - truth[pair.i].t);
    pair.point_j = truth[pair.j].R.transpose() * (world - truth[pair.j].t);
    pair.weight = 0.5 + static_cast<double>(k % 3);
    graph.point_pairs.push_back(pair);
  }
  ASSERT_EQ(poseGraphError(graph), "");
  for (const PosePointPair& pair : graph.point_pairs) {
    EXPECT_NEAR(pointPairCost(pair, truth), 0.0, 1e-20);
  }
  const std::vector<Pose> elsewhere = randomPoses(6, rng);
  const double cost = poseGraphCost(graph, elsewhere);
  double by_hand = 0.0;
  for (const PoseGraphEdge& edge : graph.edges) by_hand += edgeCost(edge, elsewhere);
  for (const PosePointPair& pair : graph.point_pairs) {
    const Eigen::Vector3d a = elsewhere[pair.i].R * pair.point_i + elsewhere[pair.i].t;
    const Eigen::Vector3d b = elsewhere[pair.j].R * pair.point_j + elsewhere[pair.j].t;
    by_hand += pair.weight * (a - b).squaredNorm();
  }
  EXPECT_NEAR(cost, by_hand, 1e-12 * cost);
  const Eigen::SparseMatrix<double> M = poseGraphDataMatrix(graph);
  EXPECT_NEAR(traceForm(M, elsewhere), cost, 1e-11 * cost);
  expectSymmetricSemidefinite(M);
  PoseGraph bad = graph;
  bad.point_pairs[3].weight = -1.0;
  EXPECT_EQ(poseGraphError(bad), "point pair 3: negative weight");
  bad = graph;
  bad.point_pairs[5].j = bad.point_pairs[5].i;
  EXPECT_EQ(poseGraphError(bad), "point pair 5: from a pose to itself");
  bad = graph;
  bad.point_pairs[0].point_j.x() = std::nan("");
  EXPECT_EQ(poseGraphError(bad), "point pair 0: non-finite value");
}

TEST(PoseGraph, IsotropicWeightsOfAnInformationMatrix) {
  Eigen::Matrix<double, 6, 6> information = Eigen::Matrix<double, 6, 6>::Zero();
  information.diagonal() << 100.0, 100.0, 100.0, 25.0, 25.0, 25.0;
  IsotropicWeights weights = isotropicWeights(information);
  EXPECT_DOUBLE_EQ(weights.tau, 100.0);   // 3 / (3 / 100)
  EXPECT_DOUBLE_EQ(weights.kappa, 12.5);  // 3 / (2 * 3 / 25)
  // Anisotropic blocks: tau = 3 / (1/1 + 1/2 + 1/4), kappa = 3 / (2 (1/10 + 1/20 + 1/40)).
  information.diagonal() << 1.0, 2.0, 4.0, 10.0, 20.0, 40.0;
  weights = isotropicWeights(information);
  EXPECT_NEAR(weights.tau, 3.0 / 1.75, 1e-15);
  EXPECT_NEAR(weights.kappa, 3.0 / 0.35, 1e-13);
  information(3, 3) = -1.0;
  EXPECT_EQ(isotropicWeights(information).kappa, 0.0);
}

TEST(PoseGraph, ReportsWhyAGraphCannotBeSolved) {
  std::mt19937_64 rng(6);
  const PoseGraph good = graphOf(randomPoses(5, rng), 0.05, rng);
  EXPECT_EQ(poseGraphError(good), "");
  EXPECT_EQ(poseGraphError(PoseGraph()), "no poses");
  PoseGraph bad = good;
  bad.edges[2].j = 9;
  EXPECT_EQ(poseGraphError(bad), "edge 2: pose index out of range (5 poses)");
  bad = good;
  bad.edges[1].j = bad.edges[1].i;
  EXPECT_EQ(poseGraphError(bad), "edge 1: from a pose to itself");
  bad = good;
  bad.edges[0].tau = -1.0;
  EXPECT_EQ(poseGraphError(bad), "edge 0: negative weight");
  bad = good;
  bad.edges[3].t_ij(1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(poseGraphError(bad), "edge 3: non-finite value");
  bad = good;
  bad.edges[0].R_ij(0, 0) += 1e-3;
  EXPECT_EQ(poseGraphError(bad), "edge 0: measured R_ij is not a rotation");
  bad = good;
  bad.pose_count = 6;  // pose 5 has no edge
  EXPECT_EQ(poseGraphError(bad), "poses not connected by edges of positive translation weight");
  bad = good;
  for (PoseGraphEdge& edge : bad.edges) edge.kappa = 0.0;
  EXPECT_EQ(poseGraphError(bad), "poses not connected by edges of positive rotation weight");
}

constexpr const char* kTinyGraph =
    "VERTEX_SE3:QUAT 0 0 0 0 0 0 0 1\n"
    "VERTEX_SE3:QUAT 1 1.0 0.5 -0.25 0 0 0.7071067811865476 0.7071067811865476\n"
    "# a comment line\n"
    "FIX 0\n"
    "EDGE_SE3:QUAT 0 1 1.0 0.5 -0.25 0 0 0.7071067811865476 0.7071067811865476 "
    "100 0 0 0 0 0 100 0 0 0 0 100 0 0 0 25 0 0 25 0 25\n"
    "EDGE_SE3:QUAT 1 2 0.5 0 0 0 0 0 2 4 0 0 0 0 0 4 0 0 0 0 4 0 0 0 8 0 0 8 0 8  # trailing\n";

TEST(G2oFile, ReadsVerticesEdgesAndWeights) {
  std::istringstream text(kTinyGraph);
  const G2oFile file = parseG2o(text);
  ASSERT_TRUE(file.ok()) << file.error;
  EXPECT_EQ(file.graph.pose_count, 3u);  // pose 2 appears in an edge only
  ASSERT_EQ(file.graph.edges.size(), 2u);
  const PoseGraphEdge& first = file.graph.edges[0];
  EXPECT_EQ(first.i, 0u);
  EXPECT_EQ(first.j, 1u);
  const Eigen::Matrix3d quarter_turn =
      Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).matrix();
  EXPECT_LT((first.R_ij - quarter_turn).norm(), 1e-15);
  EXPECT_EQ(first.t_ij, Eigen::Vector3d(1.0, 0.5, -0.25));
  EXPECT_DOUBLE_EQ(first.tau, 100.0);
  EXPECT_DOUBLE_EQ(first.kappa, 12.5);
  // (0, 0, 0, 2) normalises to the identity.
  EXPECT_LT((file.graph.edges[1].R_ij - Eigen::Matrix3d::Identity()).norm(), 1e-15);
  EXPECT_DOUBLE_EQ(file.graph.edges[1].kappa, 4.0);  // 3 / (2 * 3 / 8)
  ASSERT_EQ(file.initial_poses.size(), 3u);
  EXPECT_LT((file.initial_poses[1].R - quarter_turn).norm(), 1e-15);
  EXPECT_EQ(file.initial_poses[2].t, Eigen::Vector3d::Zero());
  EXPECT_EQ(poseGraphError(file.graph), "");

  // Written and read back: the same graph, to rounding of the quaternions.
  std::ostringstream written;
  writeG2o(written, file, file.initial_poses);
  std::istringstream again(written.str());
  const G2oFile reread = parseG2o(again);
  ASSERT_TRUE(reread.ok()) << reread.error;
  ASSERT_EQ(reread.graph.edges.size(), 2u);
  for (std::size_t k = 0; k < 2; ++k) {
    EXPECT_LT((reread.graph.edges[k].R_ij - file.graph.edges[k].R_ij).norm(), 1e-15);
    EXPECT_EQ(reread.graph.edges[k].t_ij, file.graph.edges[k].t_ij);
    EXPECT_EQ(reread.information[k], file.information[k]);
  }
  EXPECT_LT((reread.initial_poses[1].R - file.initial_poses[1].R).norm(), 1e-15);
}

TEST(G2oFile, RejectsMalformedLinesWithTheirNumber) {
  const std::pair<const char*, const char*> cases[] = {
      {"VERTEX_SE3:QUAT 0 0 0 0 0 0 0 1\nVERTEX_SE2 1 0 0 0\n",
       "unsupported record VERTEX_SE2 (VERTEX_SE3:QUAT, EDGE_SE3:QUAT or FIX)"},
      {"\nVERTEX_SE3:QUAT 0 0 0 0 0 0 1\n", "VERTEX_SE3:QUAT needs 8 numbers, got 7"},
      {"\nVERTEX_SE3:QUAT 0 0 x 0 0 0 0 1\n", "not a number in VERTEX_SE3:QUAT"},
      {"\nVERTEX_SE3:QUAT 0 0 0 0 0 0 0 0\n", "zero quaternion"},
      {"\nVERTEX_SE3:QUAT -1 0 0 0 0 0 0 1\n", "pose index is not a non-negative integer"},
      {"\nVERTEX_SE3:QUAT 0 0 nan 0 0 0 0 1\n", "non-finite value"},
      {"\nEDGE_SE3:QUAT 0 1 0 0 0 0 0 0 1 1 0 0 0 0 0 1 0 0 0 0 1 0 0 0 1 0 0 1 0 -1\n",
       "information matrix is not positive definite"},
  };
  for (const auto& [text, reason] : cases) {
    std::istringstream input(text);
    const G2oFile file = parseG2o(input);
    EXPECT_EQ(file.error, reason) << text;
    ASSERT_TRUE(file.error_line.has_value()) << text;
    EXPECT_EQ(*file.error_line, 2) << text;
    EXPECT_EQ(describeError("g.g2o", file), "g.g2o:2: " + std::string(reason));
  }
  const G2oFile missing = readG2oFile("/nonexistent/graph.g2o");
  EXPECT_EQ(describeError("/nonexistent/graph.g2o", missing),
            "/nonexistent/graph.g2o: cannot open the file");
}

TEST(G2oFile, ReadsTheBenchmarkGraphs) {
  const std::filesystem::path folder = std::filesystem::path(CERTREG_SHARED_DATA_DIR) / "posegraph";
  if (!std::filesystem::is_directory(folder)) {
    GTEST_SKIP() << "no pose graphs at " << folder << " (the shared data folder is absent)";
  }
  const std::tuple<const char*, std::size_t, std::size_t> graphs[] = {
      {"tinyGrid3D.g2o", 9, 11},
      {"smallGrid3D.g2o", 125, 297},
      {"sphere2500.g2o", 2500, 4949},
      {"parking-garage.g2o", 1661, 6275}};
  for (const auto& [name, poses, edges] : graphs) {
    const G2oFile file = readG2oFile((folder / name).string());
    ASSERT_TRUE(file.ok()) << describeError(name, file);
    EXPECT_EQ(file.graph.pose_count, poses) << name;
    EXPECT_EQ(file.graph.edges.size(), edges) << name;
    EXPECT_EQ(poseGraphError(file.graph), "") << name;
  }
}

}  // namespace
}  // namespace certreg
