#include "certreg/robust_registration.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <optional>
#include <string>
#include <utility>

#include "pruning.hpp"

namespace certreg {

Eigen::Matrix4d RobustResult::T_target_source() const {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = R_target_source;
  T.topRightCorner<3, 1>() = t_target_source;
  return T;
}

RegistrationResult RobustResult::asRegistrationResult() const {
  RegistrationResult result = inlier_result;
  result.status = status;
  result.R_target_source = R_target_source;
  result.t_target_source = t_target_source;
  result.solve_time_us = solve_time_us;
  result.offending_index = offending_index;
  result.reason = reason;
  return result;
}

namespace {

// Why the settings cannot be used for `count` correspondences; empty when they can.
std::string settingsError(const RobustSettings& settings, std::size_t count) {
  const auto usable = [](double bound) { return bound > 0.0 && std::isfinite(bound); };
  if (!settings.noise_bounds.empty()) {
    if (settings.noise_bounds.size() != count) {
      return "noise_bounds has " + std::to_string(settings.noise_bounds.size()) + " values for " +
             std::to_string(count) + " correspondences";
    }
    for (std::size_t i = 0; i < count; ++i) {
      if (!usable(settings.noise_bounds[i])) {
        return "noise bound " + std::to_string(i) + " is not a positive finite number";
      }
    }
  } else if (!usable(settings.noise_bound)) {
    return "the noise bound must be a positive finite number";
  }
  if (!(settings.mu_factor > 1.0) || !std::isfinite(settings.mu_factor)) {
    return "mu_factor must be a finite number above 1";
  }
  if (settings.max_iterations < 0) return "max_iterations must not be negative";
  if (!(settings.anchor_bound >= 0.0) || !std::isfinite(settings.anchor_bound)) {
    return "anchor_bound must be a finite number, 0 or more";
  }
  if (!(settings.clique_search_seconds >= 0.0)) {
    return "clique_search_seconds must not be negative";
  }
  if (!(settings.max_graph_density >= 0.0 && settings.max_graph_density <= 1.0)) {
    return "max_graph_density must be in [0, 1]";
  }
  if (!(settings.weight_tolerance >= 0.0 && settings.weight_tolerance < 0.5)) {
    return "weight_tolerance must be in [0, 0.5)";
  }
  return {};
}

// The TLS weight of a residual r^2 with bound c^2 at mu: the minimiser of GNC's surrogate
// (Yang et al. 2020, Prop. 4): 1 inside mu / (mu + 1) c^2, 0 beyond (mu + 1) / mu c^2, and
// c / r sqrt(mu (mu + 1)) - mu between.
double tlsWeight(double r2, double c2, double mu) {
  if (r2 <= mu / (mu + 1.0) * c2) return 1.0;
  if (r2 >= (mu + 1.0) / mu * c2) return 0.0;
  return std::sqrt(c2 / r2 * mu * (mu + 1.0)) - mu;
}

void squaredResiduals(const std::vector<Correspondence>& correspondences, const Eigen::Matrix3d& R,
                      const Eigen::Vector3d& t, std::vector<double>& r2) {
  for (std::size_t i = 0; i < correspondences.size(); ++i) {
    r2[i] = squaredDistance(correspondences[i], R, t);
  }
}

// The squared residuals that decide inliers and the TLS cost: with an anchor bound, a line or
// plane whose anchor is farther than it from R x + t is an outlier whatever its distance
// (infinite residual).
void selectionResiduals(const std::vector<Correspondence>& correspondences,
                        const Eigen::Matrix3d& R, const Eigen::Vector3d& t, double anchor_bound,
                        std::vector<double>& r2) {
  squaredResiduals(correspondences, R, t, r2);
  if (!(anchor_bound > 0.0)) return;
  for (std::size_t i = 0; i < correspondences.size(); ++i) {
    const Correspondence& c = correspondences[i];
    if (c.type == PrimitiveType::kPoint) continue;
    if ((R * c.source_point + t - c.target_point).squaredNorm() > anchor_bound * anchor_bound) {
      r2[i] = std::numeric_limits<double>::infinity();
    }
  }
}

}  // namespace

bool RobustRegistration::hasCliqueSearch() { return haveCliqueSearch(); }

RobustRegistration::RobustRegistration(RobustSettings settings)
    : settings_(std::move(settings)), registration_(settings_.registration) {}

bool RobustRegistration::graduate(const std::vector<Correspondence>& correspondences,
                                  const std::vector<double>& c2, RegistrationResult& last,
                                  GncCounts& counts, std::string& reason) {
  const std::size_t count = correspondences.size();
  last = registration_.solve(correspondences);  // weights 1
  if (last.status == RegistrationStatus::kInvalidInput) {
    reason = last.reason;
    return false;
  }
  std::vector<double> r2(count);
  squaredResiduals(correspondences, last.R_target_source, last.t_target_source, r2);
  // The largest mu at which the surrogate is convex at every residual (Yang et al. 2020, Rem. 5).
  double mu = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < count; ++i) {
    if (2.0 * r2[i] > c2[i]) mu = std::min(mu, c2[i] / (2.0 * r2[i] - c2[i]));
  }
  std::vector<double> weights(count, 1.0);
  std::vector<Correspondence> weighted;
  weighted.reserve(count);
  for (int iteration = 0; std::isfinite(mu) && iteration < settings_.max_iterations; ++iteration) {
    double change = 0.0;
    bool binary = true;
    for (std::size_t i = 0; i < count; ++i) {
      const double w = tlsWeight(r2[i], c2[i], mu);
      change = std::max(change, std::abs(w - weights[i]));
      binary = binary && std::min(w, 1.0 - w) <= settings_.weight_tolerance;
      weights[i] = w;
    }
    if (binary && change <= settings_.weight_tolerance) break;
    weighted.clear();
    for (std::size_t i = 0; i < count; ++i) {
      if (weights[i] <= 0.0) continue;
      weighted.push_back(correspondences[i]);
      weighted.back().weight *= weights[i];
    }
    RegistrationResult current = registration_.solve(weighted, last);
    ++counts.iterations;
    if (current.status == RegistrationStatus::kInvalidInput) break;  // too few weighted: stop
    counts.warm_starts += current.warm_started ? 1 : 0;
    last = std::move(current);
    squaredResiduals(correspondences, last.R_target_source, last.t_target_source, r2);
    mu *= settings_.mu_factor;
  }
  return true;
}

RobustResult RobustRegistration::certifyInliers(const std::vector<Correspondence>& correspondences,
                                                const std::vector<double>& c2,
                                                const RegistrationResult& start,
                                                GncCounts& counts) {
  const std::size_t count = correspondences.size();
  RobustResult result;
  Pose pose{start.R_target_source, start.t_target_source};
  const RegistrationResult* previous = &start;
  std::vector<double> r2(count);
  selectionResiduals(correspondences, pose.R, pose.t, settings_.anchor_bound, r2);
  std::vector<std::size_t> inliers;
  for (std::size_t i = 0; i < count; ++i) {
    if (r2[i] <= c2[i]) inliers.push_back(i);
  }
  std::vector<Correspondence> subset;
  for (int round = 0; round < kSelectionRounds; ++round) {
    subset.clear();
    for (const std::size_t i : inliers) subset.push_back(correspondences[i]);
    result.inlier_result = registration_.solve(subset, *previous);
    result.inliers = inliers;
    if (result.inlier_result.status == RegistrationStatus::kInvalidInput) break;
    ++counts.inlier_solves;
    counts.warm_starts += result.inlier_result.warm_started ? 1 : 0;
    previous = &result.inlier_result;
    pose = {result.inlier_result.R_target_source, result.inlier_result.t_target_source};
    selectionResiduals(correspondences, pose.R, pose.t, settings_.anchor_bound, r2);
    std::vector<std::size_t> reselected;
    for (std::size_t i = 0; i < count; ++i) {
      if (r2[i] <= c2[i]) reselected.push_back(i);
    }
    if (reselected == inliers) break;
    inliers = std::move(reselected);
  }
  result.R_target_source = pose.R;
  result.t_target_source = pose.t;
  selectionResiduals(correspondences, pose.R, pose.t, settings_.anchor_bound, r2);
  result.tls_cost = 0.0;
  for (std::size_t i = 0; i < count; ++i) result.tls_cost += std::min(r2[i], c2[i]);
  if (result.inlier_result.status == RegistrationStatus::kInvalidInput) {
    result.status = RegistrationStatus::kDegenerate;
    result.reason = "the " + std::to_string(result.inliers.size()) +
                    " inliers do not determine the pose: " + result.inlier_result.reason;
  } else {
    result.status = result.inlier_result.status;
    result.reason = result.inlier_result.reason;
  }
  return result;
}

RobustResult RobustRegistration::solve(const std::vector<Correspondence>& correspondences) {
  const auto start = std::chrono::steady_clock::now();
  RobustResult result;
  const auto finish = [&](RobustResult& chosen) {
    chosen.solve_time_us =
        std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start).count();
    return chosen;
  };
  const std::size_t count = correspondences.size();
  if (count == 0) {
    result.reason = "no correspondences";
    return finish(result);
  }
  result.reason = settingsError(settings_, count);
  if (!result.reason.empty()) return finish(result);
  for (std::size_t i = 0; i < count; ++i) {
    const CorrespondenceError error = validateCorrespondence(correspondences[i]);
    if (error != CorrespondenceError::kNone) {
      result.offending_index = i;
      result.reason = toString(error);
      return finish(result);
    }
  }
  std::vector<double> c2(count);
  for (std::size_t i = 0; i < count; ++i) {
    const double c =
        settings_.noise_bounds.empty() ? settings_.noise_bound : settings_.noise_bounds[i];
    c2[i] = c * c;
  }

  // Candidate poses: GNC on the graph's vertices in the best-consensus clique with every other
  // correspondence, and GNC on every correspondence when there is no clique candidate (or as a
  // cross-check); the candidate whose certified inlier fit has the lowest TLS cost over every
  // correspondence (the global consensus) is the answer.
  GncCounts counts;
  RegistrationResult last;
  std::optional<RobustResult> best;
  const auto consider = [&](RobustResult candidate) {
    if (!best || candidate.tls_cost < best->tls_cost) best = std::move(candidate);
  };
  if (settings_.clique_pruning) {
    const GraphSettings graph{settings_.anchor_bound, settings_.max_graph_density};
    const std::vector<std::size_t> clique =
        consensusPoints(correspondences, c2, {graph, settings_.clique_search_seconds});
    if (!clique.empty()) {
      std::vector<char> kept(count, 1);
      for (std::size_t i = 0; i < count; ++i) {
        kept[i] = isGraphVertex(correspondences[i], graph) ? 0 : 1;
      }
      for (const std::size_t i : clique) kept[i] = 1;
      std::vector<Correspondence> pruned;
      std::vector<double> pruned_c2;
      for (std::size_t i = 0; i < count; ++i) {
        if (kept[i] == 0) continue;
        pruned.push_back(correspondences[i]);
        pruned_c2.push_back(c2[i]);
      }
      std::string reason;
      if (graduate(pruned, pruned_c2, last, counts, reason)) {
        consider(certifyInliers(correspondences, c2, last, counts));
      }
    }
  }
  if (!best || best->status == RegistrationStatus::kDegenerate || settings_.cross_check) {
    if (!graduate(correspondences, c2, last, counts, result.reason)) return finish(result);
    consider(certifyInliers(correspondences, c2, last, counts));
  }
  result = std::move(*best);
  result.gnc_iterations = counts.iterations;
  result.inlier_solves = counts.inlier_solves;
  result.warm_starts = counts.warm_starts;
  return finish(result);
}

}  // namespace certreg
