#pragma once

#include <pcl/common/transforms.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_representation.h>
#include <pcl/registration/icp.h>

#include <chrono>
#include <memory>
#include <utility>

#include "certreg/pcl/feature_registration.hpp"
#include "certreg/pcl/transformation_estimation_certified.hpp"
#include "certreg/so3.hpp"

namespace certreg {

namespace feature_registration_detail {
inline double millisecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
      .count();
}
}  // namespace feature_registration_detail

template <typename PointSource, typename PointTarget, typename FeatureT>
FeatureRegistration<PointSource, PointTarget, FeatureT>::FeatureRegistration() {
  Base::reg_name_ = "certreg::FeatureRegistration";
}

template <typename PointSource, typename PointTarget, typename FeatureT>
void FeatureRegistration<PointSource, PointTarget, FeatureT>::setSourceFeatures(
    const typename FeatureCloud::ConstPtr& features) {
  source_features_ = features;
}

template <typename PointSource, typename PointTarget, typename FeatureT>
void FeatureRegistration<PointSource, PointTarget, FeatureT>::setTargetFeatures(
    const typename FeatureCloud::ConstPtr& features) {
  target_features_ = features;
}

template <typename PointSource, typename PointTarget, typename FeatureT>
void FeatureRegistration<PointSource, PointTarget, FeatureT>::setRefinement(
    int max_iterations, double max_correspondence_distance) {
  refinement_iterations_ = max_iterations;
  refinement_distance_ = max_correspondence_distance;
}

template <typename PointSource, typename PointTarget, typename FeatureT>
std::vector<std::pair<std::size_t, std::size_t>>
FeatureRegistration<PointSource, PointTarget, FeatureT>::matchFeatures() const {
  const pcl::DefaultPointRepresentation<FeatureT> representation;
  pcl::KdTreeFLANN<FeatureT> target_tree;
  target_tree.setInputCloud(target_features_);  // skips the invalid (non-finite) features
  const int k = matching_ == FeatureMatching::kMutual ? 1 : k_best_;
  std::vector<std::pair<std::size_t, std::size_t>> matches;
  std::vector<int> found(static_cast<std::size_t>(k));
  std::vector<float> distances(static_cast<std::size_t>(k));
  for (std::size_t i = 0; i < source_features_->size(); ++i) {
    const FeatureT& feature = (*source_features_)[i];
    if (!representation.isValid(feature)) continue;
    const int n = target_tree.nearestKSearch(feature, k, found, distances);
    for (int j = 0; j < n; ++j) matches.emplace_back(i, static_cast<std::size_t>(found[j]));
  }
  if (matching_ != FeatureMatching::kMutual || matches.empty()) return matches;
  pcl::KdTreeFLANN<FeatureT> source_tree;
  source_tree.setInputCloud(source_features_);
  std::vector<std::pair<std::size_t, std::size_t>> mutual;
  for (const auto& [i, j] : matches) {
    if (source_tree.nearestKSearch((*target_features_)[j], 1, found, distances) == 1 &&
        static_cast<std::size_t>(found[0]) == i) {
      mutual.emplace_back(i, j);
    }
  }
  return mutual;
}

template <typename PointSource, typename PointTarget, typename FeatureT>
void FeatureRegistration<PointSource, PointTarget, FeatureT>::computeTransformation(
    PointCloudSource& output, const Matrix4& guess) {
  Base::converged_ = false;
  robust_result_ = {};
  refinement_result_ = {};
  match_count_ = 0;
  reason_.clear();
  times_ = {};
  using feature_registration_detail::millisecondsSince;
  auto start = std::chrono::steady_clock::now();
  T_target_source_ = guess.template cast<double>();
  Base::final_transformation_ = guess;
  const auto fail = [&](std::string why) {
    reason_ = std::move(why);
    pcl::transformPointCloud(*Base::input_, output, Base::final_transformation_);
  };
  if (!source_features_ || !target_features_) return fail("no source or target features set");
  if (source_features_->size() != Base::input_->size() ||
      target_features_->size() != Base::target_->size()) {
    return fail("the features are not one per point of their cloud");
  }
  if (!(k_best_ >= 1)) return fail("k best must be at least 1");
  const std::vector<std::pair<std::size_t, std::size_t>> matches = matchFeatures();
  match_count_ = matches.size();
  times_.matching_ms = millisecondsSince(start);
  start = std::chrono::steady_clock::now();
  std::vector<Correspondence> correspondences;
  correspondences.reserve(matches.size());
  for (const auto& [i, j] : matches) {
    const auto& x = (*Base::input_)[i];
    const auto& y = (*Base::target_)[j];
    const Eigen::Vector3d source(x.x, x.y, x.z);
    correspondences.push_back(Correspondence::pointToPoint(
        T_target_source_.topLeftCorner<3, 3>() * source + T_target_source_.topRightCorner<3, 1>(),
        Eigen::Vector3d(y.x, y.y, y.z)));
  }
  robust_result_ = RobustRegistration(robust_settings_).solve(correspondences);
  times_.robust_ms = millisecondsSince(start);
  if (robust_result_.status == RegistrationStatus::kInvalidInput) {
    return fail("robust estimate: " + robust_result_.reason);
  }
  T_target_source_ = robust_result_.T_target_source() * T_target_source_;
  Base::final_transformation_ = T_target_source_.cast<float>();
  if (refinement_iterations_ > 0) {
    start = std::chrono::steady_clock::now();
    refine(output);
    times_.refinement_ms = millisecondsSince(start);
  } else {
    pcl::transformPointCloud(*Base::input_, output, Base::final_transformation_);
    Base::converged_ = robust_result_.certified();
  }
  if (!Base::converged_ && reason_.empty()) {
    reason_ = "robust estimate " + std::string(toString(robust_result_.status)) +
              (robust_result_.reason.empty() ? "" : ": " + robust_result_.reason);
  }
}

template <typename PointSource, typename PointTarget, typename FeatureT>
void FeatureRegistration<PointSource, PointTarget, FeatureT>::refine(PointCloudSource& output) {
  using Estimator = TransformationEstimationCertified<PointSource, PointTarget, float>;
  pcl::IterativeClosestPoint<PointSource, PointTarget, float> icp;
  auto estimator = std::make_shared<Estimator>();
  icp.setTransformationEstimation(estimator);
  icp.setInputSource(Base::input_);
  icp.setInputTarget(Base::target_);
  icp.setMaxCorrespondenceDistance(refinement_distance_);
  icp.setMaximumIterations(refinement_iterations_);
  icp.setTransformationEpsilon(1e-10);
  icp.align(output, Base::final_transformation_);
  refinement_result_ = estimator->lastCertificate();
  // float from ICP; the rotation projected back onto SO(3) in double.
  Eigen::Matrix4d T = icp.getFinalTransformation().template cast<double>();
  T.topLeftCorner<3, 3>() = projectToSO3(T.topLeftCorner<3, 3>());
  T_target_source_ = T;
  Base::final_transformation_ = T.cast<float>();
  Base::converged_ = robust_result_.certified() && icp.hasConverged();
  if (robust_result_.certified() && !icp.hasConverged()) reason_ = "ICP did not converge";
}

}  // namespace certreg
