#include "pruning.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <mutex>
#include <optional>

#ifdef CERTREG_HAVE_CLIQUER
#include "maximum_clique.h"
#endif

namespace certreg {
namespace {

// A maximum clique whose fit agrees with at least this fraction of its size is taken as rigid.
// On the bunny benchmark the inliers' cliques have 0.94 to 0.99, the outliers' at 99% outliers
// at most 0.73.
constexpr double kRigidCliqueFraction = 0.9;

// The vertices of highest degree among which the seed of the first clique search is chosen.
constexpr int kSeedVertices = 64;
constexpr int kSeedCandidates = 8;

// A greedy clique through a vertex stands when the core of its neighbours that could hold a
// larger one is at most this fraction larger than it.
constexpr double kCoreSlack = 0.05;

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

// A clique of v with its neighbours w >= from, greedy: the neighbours in `order`, each kept
// when adjacent to all kept before. Into `clique`, without v.
void greedyClique(const ConsistencyGraph& graph, int v, int from, const std::vector<int>& order,
                  std::vector<int>& clique) {
  const std::uint64_t* row_v = graph.row(v);
  std::vector<std::uint64_t> kept(static_cast<std::size_t>(graph.words), 0);
  clique.clear();
  for (const int w : order) {
    if (w < from || !hasEdge(row_v, w)) continue;
    const std::uint64_t* row_w = graph.row(w);
    bool adjacent = true;
    for (int k = 0; k < graph.words && adjacent; ++k) adjacent = (kept[k] & ~row_w[k]) == 0;
    if (!adjacent) continue;
    setBit(kept.data(), w);
    clique.push_back(w);
  }
}

// The neighbours w >= from of a vertex v: as bits, in ascending order, and the degree of each
// among them (indexed by vertex).
struct Neighbourhood {
  std::vector<std::uint64_t> bits;
  std::vector<int> members;
  std::vector<int> degree;
};

Neighbourhood neighbourhoodOf(const ConsistencyGraph& graph, int v, int from) {
  Neighbourhood out;
  out.bits.assign(graph.row(v), graph.row(v) + graph.words);
  for (int w = 0; w < std::min(from, graph.vertices()); ++w) clearBit(out.bits.data(), w);
  out.degree.assign(graph.points.size(), 0);
  for (int w = 0; w < graph.vertices(); ++w) {
    if (!hasEdge(out.bits.data(), w)) continue;
    out.members.push_back(w);
    out.degree[w] = countCommon(graph.row(w), out.bits.data(), graph.words);
  }
  return out;
}

// The members of a neighbourhood by decreasing degree among them.
std::vector<int> byDegree(const Neighbourhood& neighbourhood) {
  std::vector<int> members = neighbourhood.members;
  std::stable_sort(members.begin(), members.end(),
                   [&](int a, int b) { return neighbourhood.degree[a] > neighbourhood.degree[b]; });
  return members;
}

// The members of v's neighbourhood (neighbourhoodOf) that can be in a clique through v of at
// least `size` vertices, into `candidates`, and their induced graph's bit rows into `rows`
// (words_out words a row): the members with fewer than size - 2 neighbours among those left are
// removed until none is (a core), as a member of such a clique has size - 2 neighbours in it
// besides v. Consumes the neighbourhood's bits and degrees.
void cliqueCandidates(const ConsistencyGraph& graph, Neighbourhood& neighbourhood, int size,
                      std::vector<int>& candidates, std::vector<std::uint64_t>& rows,
                      int& words_out) {
  std::uint64_t* alive = neighbourhood.bits.data();
  std::vector<int>& degree = neighbourhood.degree;
  const int needed = size - 2;
  std::vector<int> removed;
  for (const int w : neighbourhood.members) {
    if (degree[w] >= needed) continue;
    removed.push_back(w);
    clearBit(alive, w);
  }
  while (!removed.empty()) {
    const int u = removed.back();
    removed.pop_back();
    for (int k = 0; k < graph.words; ++k) {
      for (std::uint64_t word = graph.row(u)[k] & alive[k]; word != 0; word &= word - 1) {
        const int w = 64 * k + __builtin_ctzll(word);
        if (--degree[w] == needed - 1) {
          removed.push_back(w);
          clearBit(alive, w);
        }
      }
    }
  }
  candidates.clear();
  for (const int w : neighbourhood.members) {
    if (hasEdge(alive, w)) candidates.push_back(w);
  }
  const int d = static_cast<int>(candidates.size());
  words_out = (d + 63) / 64;
  rows.assign(static_cast<std::size_t>(d) * words_out, 0);
  for (int a = 0; a < d; ++a) {
    std::uint64_t* target = rows.data() + static_cast<std::size_t>(a) * words_out;
    for (int b = 0; b < d; ++b) {
      if (hasEdge(graph.row(candidates[a]), candidates[b])) setBit(target, b);
    }
  }
}

// Maximum cliques through single vertices, scored as they are found.
class CliquesThrough {
 public:
  CliquesThrough(const ConsistencyGraph& graph, ConsensusScore& score, std::vector<int> order)
      : graph_(graph), score_(score), order_(std::move(order)), members_(graph.points.size() + 1) {}

  const std::vector<int>& order() const { return order_; }

  // The size of a greedy clique of v with its neighbours w >= from, taken in decreasing order
  // of their degree in the whole graph or, when `local`, among those neighbours (better, slower).
  int greedySize(int v, int from, bool local) {
    if (local) neighbourhood_ = neighbourhoodOf(graph_, v, from);
    greedyClique(graph_, v, from, local ? byDegree(*neighbourhood_) : order_, greedy_);
    if (!local) neighbourhood_.reset();
    return static_cast<int>(greedy_.size()) + 1;
  }

  // A maximum clique of v with its neighbours w >= from, scored, unless they are too few to beat
  // the best consensus; its size (0 when skipped). The greedy clique bounds it below, so only
  // the core of neighbours that can hold a larger one is searched, for at most `seconds`: when
  // the time is up, the greedy clique is scored.
  int scoreClique(int v, int from, bool local, double seconds) {
    const int lower = greedySize(v, from, local);
    if (lower < 3 || lower < score_.bestSize()) return 0;
    if (!neighbourhood_) neighbourhood_ = neighbourhoodOf(graph_, v, from);
    int words = 0;
    cliqueCandidates(graph_, *neighbourhood_, lower + 1, candidates_, rows_, words);
    neighbourhood_.reset();
    int size = 0;
    // The exact search only when the core can hold a clique clearly larger than the greedy one:
    // Cliquer is slow on large near-complete cores (30 ms on 505 vertices at 50% outliers),
    // and a clique a few vertices larger changes no consensus (its fit is refitted on it).
    if (static_cast<double>(candidates_.size()) >
            (1.0 + kCoreSlack) * static_cast<double>(greedy_.size()) &&
        seconds > 0.0) {
      size = certreg_maximum_clique(static_cast<int>(candidates_.size()), rows_.data(), words,
                                    seconds, members_.data());
      for (int k = 0; k < size; ++k) members_[k] = candidates_[members_[k]];
    }
    if (size < static_cast<int>(greedy_.size())) {
      std::copy(greedy_.begin(), greedy_.end(), members_.begin());
      size = static_cast<int>(greedy_.size());
    }
    members_[size] = v;
    score_.score(members_.data(), size + 1);
    return size + 1;
  }

 private:
  const ConsistencyGraph& graph_;
  ConsensusScore& score_;
  std::vector<int> order_;                      // by decreasing degree
  std::optional<Neighbourhood> neighbourhood_;  // of the last local greedySize
  std::vector<int> greedy_, candidates_;
  std::vector<std::uint64_t> rows_;
  std::vector<int> members_;
};

#endif

std::vector<std::size_t> toCorrespondences(const ConsistencyGraph& graph,
                                           const std::vector<int>& vertices) {
  std::vector<std::size_t> indices;
  indices.reserve(vertices.size());
  for (const int v : vertices) indices.push_back(graph.points[static_cast<std::size_t>(v)]);
  return indices;
}

}  // namespace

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
                                         const CliqueSearchSettings& /*settings*/) {
  return {};
}
#else
std::vector<std::size_t> consensusPoints(const std::vector<Correspondence>& correspondences,
                                         const std::vector<double>& c2,
                                         const CliqueSearchSettings& settings) {
  const auto start = std::chrono::steady_clock::now();
  const ConsistencyGraph graph = consistencyGraph(correspondences, c2, settings.graph);
  if (graph.vertices() < 3 || graph.rows.empty() || graph.density() > settings.graph.max_density) {
    return {};
  }
  const auto seconds_left = [&] {
    return settings.seconds -
           std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };
  ConsensusScore score(graph);
  const std::lock_guard<std::mutex> lock(cliquerLock());
  // Inliers have the most consistent pairs (their own clique on top of chance agreements), so
  // among the vertices of highest degree the one with the largest greedy clique is tried first:
  // when its maximum clique is rigid it is the answer, found in a fraction of the graph.
  CliquesThrough cliques(graph, score, verticesByDegree(graph));
  // The seed: of the vertices of highest degree, the few adjacent to most of the others (the
  // inliers among them are a clique), and of those the one with the largest greedy clique.
  const int top = std::min(kSeedVertices, graph.vertices());
  std::vector<std::pair<int, int> > adjacency;  // (-adjacent, vertex)
  for (int a = 0; a < top; ++a) {
    const int v = cliques.order()[static_cast<std::size_t>(a)];
    const std::uint64_t* row = graph.row(v);
    int adjacent = 0;
    for (int b = 0; b < top; ++b)
      adjacent += hasEdge(row, cliques.order()[static_cast<std::size_t>(b)]);
    adjacency.emplace_back(-adjacent, v);
  }
  std::sort(adjacency.begin(), adjacency.end());
  int seed = -1, seed_size = 0;
  for (int k = 0; k < std::min(kSeedCandidates, top); ++k) {
    const int v = adjacency[static_cast<std::size_t>(k)].second;
    const int size = cliques.greedySize(v, 0, true);
    if (size > seed_size) {
      seed = v;
      seed_size = size;
    }
  }
  int largest = seed < 0 ? 0 : cliques.scoreClique(seed, 0, true, seconds_left());
  if (largest > 0 && score.bestSize() >= kRigidCliqueFraction * largest) {
    return toCorrespondences(graph, score.best());
  }
  std::vector<int> members(graph.points.size());
  largest = certreg_maximum_clique(graph.vertices(), graph.rows.data(), graph.words, seconds_left(),
                                   members.data());
  if (largest <= 0) return toCorrespondences(graph, score.best());
  score.score(members.data(), largest);
  if (score.bestSize() >= kRigidCliqueFraction * largest) {
    return toCorrespondences(graph, score.best());
  }
  // A maximum clique of each vertex's later neighbours, with the vertex: the largest clique whose
  // first vertex it is, so the inliers' clique is among them once its first inlier is reached.
  for (int v = 0; v < graph.vertices() && seconds_left() > 0.0; ++v)
    cliques.scoreClique(v, v + 1, false, seconds_left());
  return toCorrespondences(graph, score.best());
}
#endif

}  // namespace certreg
