#pragma once

// Registration with outliers: graduated non-convexity on the truncated least squares cost
// (GNC-TLS; Yang, Antonante, Tzoumas, Carlone, "Graduated Non-Convexity for Robust Spatial
// Perception", RA-L 2020), with the certified weighted solve as its inner step, then the certified
// least-squares solve on the inliers it finds.
//
// What is proved: the pose is the certified global optimum of the least-squares problem on the
// returned inlier set (status kCertified, the certificate of `inlier_result`). The inlier set
// itself is the robust estimate: GNC is a heuristic for the TLS problem, and no claim is made that
// it is the TLS optimum.

#include <Eigen/Core>
#include <cstddef>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "certreg/correspondence.hpp"
#include "certreg/registration.hpp"

namespace certreg {

struct RobustSettings {
  /// The noise bound c: correspondence i is an inlier when its residual sqrt(squaredDistance) is
  /// at most c_i; the TLS cost is sum_i min(r_i^2, c_i^2). One bound for all ...
  double noise_bound = 0.0;
  /// ... or one a correspondence, in their order (when not empty, it replaces noise_bound).
  std::vector<double> noise_bounds;
  /// mu, GNC's control of the surrogate's non-convexity, grows by this factor an iteration
  /// (the paper's 1.4).
  double mu_factor = 1.4;
  int max_iterations = 100;  ///< GNC iterations at most
  /// GNC stops when every weight is within this of 0 or 1 and no weight changed by more than it
  /// in the last iteration.
  double weight_tolerance = 1e-6;
  /// Prune the plain point-to-point correspondences first: the ones that agree with the best
  /// rigid fit to a clique of their pairwise distance consistency graph (Cliquer) go to GNC with
  /// every other correspondence (src/pruning.hpp).
  bool clique_pruning = true;
  /// When positive, point-to-line and point-to-plane correspondences join the pruning with
  /// their target point as an anchor, which must lie within this distance of R x + t for an
  /// inlier: true when the line or plane was fitted around the point matched to x (ICP's
  /// neighbours, feature matches), with the matching's noise bound. A line or plane whose anchor
  /// is farther is then an outlier, whatever its distance. Without it only the plain
  /// points are pruned, and lines and planes rely on GNC alone (on the bunny benchmark planes
  /// then fail from 80% outliers; with the anchors, 20/20 at every rate up to 99%).
  double anchor_bound = 0.0;
  /// GNC on all correspondences runs when there is no clique candidate (too few plain points, a
  /// graph denser than max_graph_density) or its inliers are degenerate; with cross_check, always,
  /// and the candidate whose certified inlier fit has the lower TLS cost over all
  /// correspondences is kept.
  bool cross_check = false;
  /// The clique search scores cliques by the consensus of their rigid fit: first a maximum
  /// clique through a seed of high degree, then, when its consensus holds less than 0.9 of it,
  /// the maximum clique, then, when that is not rigid either (outliers agreeing by chance, as at
  /// 99% outliers), a maximum clique through each vertex (src/pruning.hpp).
  /// No clique search when more than this fraction of the point pairs are consistent (estimated
  /// from 32 rows first): the pairs then prune little and GNC alone is reliable (up to 50%
  /// outliers on the bunny benchmark, whose graphs have 0.21 to 0.25 at 80-99% outliers and 0.4
  /// at 50%), and exact searches in dense graphs can take exponential time.
  double max_graph_density = 0.5;
  /// The clique search's time limit, approximate (checked between Cliquer's searches and by
  /// Cliquer after each vertex of its outer loop): the best clique found by then.
  double clique_search_seconds = 2.0;
  /// The inner weighted solves and the final least-squares solve on the inliers.
  RegistrationSettings registration;
};

struct RobustResult {
  static constexpr double kNotComputed = std::numeric_limits<double>::quiet_NaN();

  /// Of the least-squares solve on the inliers (inlier_result); kDegenerate when the inliers are
  /// too few to determine the pose (m_hat < 7); kInvalidInput for bad settings or input.
  RegistrationStatus status = RegistrationStatus::kInvalidInput;
  Eigen::Matrix3d R_target_source = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t_target_source = Eigen::Vector3d::Zero();
  /// Indices into the input, ascending: the correspondences with r_i <= c_i at the returned pose
  /// (GNC's inliers, re-selected at the certified pose until the set is stable, at most
  /// kSelectionRounds times; when it is not stable by then, the set the pose was solved on).
  std::vector<std::size_t> inliers;
  double tls_cost = kNotComputed;  ///< sum_i min(r_i^2, c_i^2) at the returned pose
  int gnc_iterations = 0;  ///< weighted solves after the least-squares starts, all candidates
  int inlier_solves = 0;   ///< least-squares solves on inlier sets, all candidates
  /// Of the gnc_iterations and inlier_solves, those certified warm from the solve before
  /// (Registration::solve with a warm start): no SDP solved, the cold solve's answer.
  int warm_starts = 0;
  /// The certified least-squares solve on the inliers: cost, lower bound, gaps, certificate.
  RegistrationResult inlier_result;
  double solve_time_us = 0.0;
  std::optional<std::size_t> offending_index;  ///< the correspondence an input error is about
  std::string reason;                          ///< why the status is not certified, if known

  bool certified() const { return status == RegistrationStatus::kCertified; }
  Eigen::Matrix4d T_target_source() const;  ///< 4x4 homogeneous
  /// This result in the shape of a plain one: inlier_result (the certificate of the inliers'
  /// least-squares solve) with this result's pose, status, reason, offending index and time.
  RegistrationResult asRegistrationResult() const;
};

/// GNC-TLS over any mix of correspondences (points, lines, planes, information matrices,
/// weights). Holds the inner solver's workspace; one instance per thread.
class RobustRegistration {
 public:
  static constexpr int kSelectionRounds = 5;

  explicit RobustRegistration(RobustSettings settings = {});

  RobustResult solve(const std::vector<Correspondence>& correspondences);

  /// Whether the library was built with Cliquer (CMake option CERTREG_WITH_CLIQUER, on by
  /// default; Cliquer is GPL-2+): without it there is no clique search
  /// (clique_pruning has no effect).
  static bool hasCliqueSearch();

  const RobustSettings& settings() const { return settings_; }

 private:
  struct Pose {
    Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
    Eigen::Vector3d t = Eigen::Vector3d::Zero();
  };
  struct GncCounts {
    int iterations = 0;
    int inlier_solves = 0;
    int warm_starts = 0;
  };
  // GNC from the least-squares pose, each weighted solve warm-started from the one before; its
  // last solve into `last`; false (with the reason) when the first solve rejects the input.
  bool graduate(const std::vector<Correspondence>& correspondences, const std::vector<double>& c2,
                RegistrationResult& last, GncCounts& counts, std::string& reason);
  // The certified least-squares solve on the inliers at start's pose, re-selected until stable,
  // warm-started from `start` and then from each round's solve.
  RobustResult certifyInliers(const std::vector<Correspondence>& correspondences,
                              const std::vector<double>& c2, const RegistrationResult& start,
                              GncCounts& counts);

  RobustSettings settings_;
  Registration registration_;
};

}  // namespace certreg
