#include "pruning.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <bitset>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <mutex>

#ifdef CERTREG_HAVE_CLIQUER
#include "maximum_clique.h"
#endif

namespace certreg {
namespace {

// A maximum clique whose fit agrees with at least this fraction of its size is taken as rigid.
// On the bunny benchmark the inliers' cliques have 0.94 to 0.99, the outliers' at 99% outliers
// at most 0.73.
constexpr double kRigidCliqueFraction = 0.9;

// The plain points in structure-of-arrays form and their consistency graph as bit rows.
struct ConsistencyGraph {
  std::vector<std::size_t> points;  // vertex -> correspondence
  Eigen::Matrix3Xd x, y;
  Eigen::VectorXd slack;  // c_i / sqrt(w_i): the bound on ||R x_i + t - y_i||
  int words = 0;
  std::vector<std::uint64_t> rows;

  int vertices() const { return static_cast<int>(points.size()); }
};

ConsistencyGraph consistencyGraph(const std::vector<Correspondence>& correspondences,
                                  const std::vector<double>& c2) {
  ConsistencyGraph graph;
  for (std::size_t i = 0; i < correspondences.size(); ++i) {
    if (isPlainPoint(correspondences[i])) graph.points.push_back(i);
  }
  const auto n = static_cast<Eigen::Index>(graph.points.size());
  graph.x.resize(3, n);
  graph.y.resize(3, n);
  graph.slack.resize(n);
  for (Eigen::Index a = 0; a < n; ++a) {
    const std::size_t i = graph.points[static_cast<std::size_t>(a)];
    graph.x.col(a) = correspondences[i].source_point;
    graph.y.col(a) = correspondences[i].target_point;
    graph.slack(a) = std::sqrt(c2[i] / correspondences[i].weight);
  }
  const Eigen::Index words = (n + 63) / 64;
  graph.words = static_cast<int>(words);
  graph.rows.assign(static_cast<std::size_t>(n * words), 0);
  Eigen::VectorXd excess(n);  // | ||x_a - x_b|| - ||y_a - y_b|| | - slack_b, for b > a
  for (Eigen::Index a = 0; a + 1 < n; ++a) {
    const Eigen::Index rest = n - a - 1;
    excess.tail(rest) = ((graph.x.rightCols(rest).colwise() - graph.x.col(a)).colwise().norm() -
                         (graph.y.rightCols(rest).colwise() - graph.y.col(a)).colwise().norm())
                            .transpose()
                            .cwiseAbs() -
                        graph.slack.tail(rest);
    for (Eigen::Index b = a + 1; b < n; ++b) {
      if (!(excess(b) <= graph.slack(a))) continue;
      graph.rows[static_cast<std::size_t>(a * words + b / 64)] |= std::uint64_t{1} << (b % 64);
      graph.rows[static_cast<std::size_t>(b * words + a / 64)] |= std::uint64_t{1} << (a % 64);
    }
  }
  return graph;
}

#ifdef CERTREG_HAVE_CLIQUER
std::mutex& cliquerLock() {
  static std::mutex lock;  // Cliquer's search state is static (maximum_clique.h)
  return lock;
}

// Scores cliques by their rigid fit's truncated least-squares cost over the plain points,
// sum_v min(r_v^2 / slack_v^2, 1): the consensus counted, with ties (common when inliers are
// few) broken by the residuals. Keeps the consensus set of the best.
class ConsensusScore {
 public:
  explicit ConsensusScore(const ConsistencyGraph& graph)
      : graph_(graph),
        scaled_(graph.vertices()),
        inverse_slack2_(graph.slack.array().square().inverse()) {}

  // The fit to `members`, then the refit to its consensus.
  void score(const int* members, int size) {
    double cost = costOfFit(members, size);
    std::vector<int> consensus = consensusSet();
    if (consensus.size() < 3) return;
    const double refit = costOfFit(consensus.data(), static_cast<int>(consensus.size()));
    if (refit < cost) {
      cost = refit;
      consensus = consensusSet();
    }
    if (cost < best_cost_) {
      best_cost_ = cost;
      best_ = std::move(consensus);
    }
  }

  int bestSize() const { return static_cast<int>(best_.size()); }
  const std::vector<int>& best() const { return best_; }

 private:
  // Fits R, t to the members by least squares (Umeyama); the TLS cost of that fit.
  double costOfFit(const int* members, int size) {
    if (size < 3) {
      scaled_.setOnes();
      return static_cast<double>(graph_.vertices());
    }
    Eigen::Matrix3Xd from(3, size), to(3, size);
    for (int k = 0; k < size; ++k) {
      from.col(k) = graph_.x.col(members[k]);
      to.col(k) = graph_.y.col(members[k]);
    }
    const Eigen::Matrix4d T = Eigen::umeyama(from, to, false);
    const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
    const Eigen::Vector3d t = T.topRightCorner<3, 1>();
    scaled_ =
        ((R * graph_.x).colwise() + t - graph_.y).colwise().squaredNorm().transpose().array() *
        inverse_slack2_;
    return scaled_.min(1.0).sum();
  }

  // The vertices within their bound at the last fit.
  std::vector<int> consensusSet() const {
    std::vector<int> set;
    for (int v = 0; v < graph_.vertices(); ++v) {
      if (scaled_(v) <= 1.0) set.push_back(v);
    }
    return set;
  }

  const ConsistencyGraph& graph_;
  Eigen::ArrayXd scaled_;  // r_v^2 / slack_v^2 at the last fit
  Eigen::ArrayXd inverse_slack2_;
  double best_cost_ = std::numeric_limits<double>::infinity();
  std::vector<int> best_;
};

// The neighbours of vertex v after it, w > v with v ~ w, into `after`; their induced graph's
// bit rows into `rows` (words_out words a row).
void laterNeighbourhood(const ConsistencyGraph& graph, int v, std::vector<int>& after,
                        std::vector<std::uint64_t>& rows, int& words_out) {
  after.clear();
  const std::uint64_t* row = graph.rows.data() + static_cast<std::size_t>(v) * graph.words;
  for (int w = v + 1; w < graph.vertices(); ++w) {
    if ((row[w / 64] >> (w % 64)) & 1u) after.push_back(w);
  }
  const int d = static_cast<int>(after.size());
  words_out = (d + 63) / 64;
  rows.assign(static_cast<std::size_t>(d) * words_out, 0);
  for (int a = 0; a < d; ++a) {
    const std::uint64_t* source =
        graph.rows.data() + static_cast<std::size_t>(after[a]) * graph.words;
    std::uint64_t* target = rows.data() + static_cast<std::size_t>(a) * words_out;
    for (int b = 0; b < d; ++b) {
      if ((source[after[b] / 64] >> (after[b] % 64)) & 1u)
        target[b / 64] |= std::uint64_t{1} << (b % 64);
    }
  }
}
#endif

std::vector<std::size_t> toCorrespondences(const ConsistencyGraph& graph,
                                           const std::vector<int>& vertices) {
  std::vector<std::size_t> indices;
  indices.reserve(vertices.size());
  for (const int v : vertices) indices.push_back(graph.points[static_cast<std::size_t>(v)]);
  return indices;
}

}  // namespace

bool isPlainPoint(const Correspondence& c) {
  return c.type == PrimitiveType::kPoint && !c.information && c.weight > 0.0;
}

bool haveCliqueSearch() {
#ifdef CERTREG_HAVE_CLIQUER
  return true;
#else
  return false;
#endif
}

std::vector<std::size_t> consistentPoints(const std::vector<Correspondence>& correspondences,
                                          const std::vector<double>& c2) {
  if (!haveCliqueSearch()) return {};
  const ConsistencyGraph graph = consistencyGraph(correspondences, c2);
  if (graph.vertices() < 3) return {};
  std::vector<int> members(graph.points.size());
  int size = 0;
#ifdef CERTREG_HAVE_CLIQUER
  {
    const std::lock_guard<std::mutex> lock(cliquerLock());
    size = certreg_maximum_clique(graph.vertices(), graph.rows.data(), graph.words, HUGE_VAL,
                                  members.data());
  }
#endif
  members.resize(static_cast<std::size_t>(std::max(size, 0)));
  return toCorrespondences(graph, members);
}

#ifndef CERTREG_HAVE_CLIQUER
std::vector<std::size_t> consensusPoints(const std::vector<Correspondence>& /*correspondences*/,
                                         const std::vector<double>& /*c2*/,
                                         const CliqueSearchLimits& /*limits*/) {
  return {};
}
#else
std::vector<std::size_t> consensusPoints(const std::vector<Correspondence>& correspondences,
                                         const std::vector<double>& c2,
                                         const CliqueSearchLimits& limits) {
  const auto start = std::chrono::steady_clock::now();
  const ConsistencyGraph graph = consistencyGraph(correspondences, c2);
  if (graph.vertices() < 3) return {};
  std::int64_t edges = 0;
  for (const std::uint64_t word : graph.rows) edges += std::bitset<64>(word).count();
  const double pairs = static_cast<double>(graph.vertices()) * (graph.vertices() - 1);
  if (static_cast<double>(edges) > limits.max_density * pairs) return {};
  const auto seconds_left = [&] {
    return limits.seconds -
           std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };
  std::vector<int> members(graph.points.size());
  ConsensusScore score(graph);
  const std::lock_guard<std::mutex> lock(cliquerLock());
  const int largest = certreg_maximum_clique(graph.vertices(), graph.rows.data(), graph.words,
                                             seconds_left(), members.data());
  if (largest <= 0) return {};
  score.score(members.data(), largest);
  if (score.bestSize() >= kRigidCliqueFraction * largest) {
    return toCorrespondences(graph, score.best());
  }
  // A maximum clique of each vertex's later neighbours, with the vertex: the largest clique whose
  // first vertex it is, so the inliers' clique is among them once its first inlier is reached;
  // skipped when it cannot beat the best consensus.
  std::vector<int> after;
  std::vector<std::uint64_t> rows;
  for (int v = 0; v < graph.vertices() && seconds_left() > 0.0; ++v) {
    int words = 0;
    laterNeighbourhood(graph, v, after, rows, words);
    if (after.size() < 2 || static_cast<int>(after.size()) < score.bestSize()) continue;
    // Unlimited: the time is checked between vertices.
    const int size = certreg_maximum_clique(static_cast<int>(after.size()), rows.data(), words,
                                            HUGE_VAL, members.data());
    if (size < 2) continue;
    for (int k = 0; k < size; ++k) members[k] = after[members[k]];
    members[size] = v;
    score.score(members.data(), size + 1);
  }
  return toCorrespondences(graph, score.best());
}
#endif

}  // namespace certreg
