#pragma once

#include <pcl/point_cloud.h>
#include <pcl/registration/registration.h>

#include <Eigen/Core>
#include <cstddef>
#include <string>
#include <vector>

#include "certreg/registration.hpp"
#include "certreg/robust_registration.hpp"

namespace certreg {

/// How source features are matched to target features.
enum class FeatureMatching {
  kMutual,  ///< pairs that are each other's nearest neighbour in feature space
  kKBest,   ///< each source feature with its k nearest target features (setKBest)
};

/// Where the last align() spent its time, in milliseconds.
struct FeatureRegistrationTimes {
  double matching_ms = 0.0;
  double robust_ms = 0.0;
  double refinement_ms = 0.0;
};

/// Global registration without an initial guess, used like pcl::SampleConsensusPrerejective:
/// features of both clouds matched (setSourceFeatures, setTargetFeatures, one per point), the
/// matches registered by certreg::RobustRegistration (pruning, GNC-TLS, the certified
/// least-squares pose of the inliers), then optionally ICP with the certified step
/// (setRefinement). The guess given to align() is applied to the source first.
///
/// What is proved: the robust estimate's certificate is that of the least-squares problem on its
/// inlier matches (lastRobustResult()); with refinement, each ICP step is certified for its
/// correspondences (lastRefinementResult() holds the last). hasConverged() is true when the
/// robust estimate is certified and, with refinement, ICP converged.
template <typename PointSource, typename PointTarget, typename FeatureT>
class FeatureRegistration : public pcl::Registration<PointSource, PointTarget, float> {
 public:
  using Base = pcl::Registration<PointSource, PointTarget, float>;
  using PointCloudSource = typename Base::PointCloudSource;
  using FeatureCloud = pcl::PointCloud<FeatureT>;
  using Matrix4 = typename Base::Matrix4;

  FeatureRegistration();

  void setSourceFeatures(const typename FeatureCloud::ConstPtr& features);
  void setTargetFeatures(const typename FeatureCloud::ConstPtr& features);
  void setMatching(FeatureMatching matching) { matching_ = matching; }
  /// The target features per source feature with FeatureMatching::kKBest (>= 1; 3 by default).
  void setKBest(int k) { k_best_ = k; }
  /// The largest distance of an inlier match, in the clouds' units (RobustSettings::noise_bound).
  void setNoiseBound(double c) { robust_settings_.noise_bound = c; }
  /// Every setting of the robust estimate (its noise_bound replaces setNoiseBound's).
  void setRobustSettings(const RobustSettings& settings) { robust_settings_ = settings; }
  /// ICP with the certified step after the robust estimate: at most max_iterations (0: none, the
  /// default), correspondences up to max_correspondence_distance apart.
  void setRefinement(int max_iterations, double max_correspondence_distance);

  const RobustResult& lastRobustResult() const { return robust_result_; }
  /// The certificate of the refinement's last step; status kInvalidInput without refinement.
  const RegistrationResult& lastRefinementResult() const { return refinement_result_; }
  std::size_t lastMatchCount() const { return match_count_; }
  /// The final transform in double (getFinalTransformation() is its float copy).
  const Eigen::Matrix4d& lastTransformation() const { return T_target_source_; }
  const FeatureRegistrationTimes& lastTimes() const { return times_; }
  /// Why the last align() did not converge; empty when it did.
  const std::string& lastReason() const { return reason_; }

 protected:
  void computeTransformation(PointCloudSource& output, const Matrix4& guess) override;

 private:
  // Matched (source index, target index) pairs of the features.
  std::vector<std::pair<std::size_t, std::size_t>> matchFeatures() const;
  // Runs ICP with the certified step from T_target_source_ on input_ and target_.
  void refine(PointCloudSource& output);

  typename FeatureCloud::ConstPtr source_features_;
  typename FeatureCloud::ConstPtr target_features_;
  FeatureMatching matching_ = FeatureMatching::kMutual;
  int k_best_ = 3;
  RobustSettings robust_settings_;
  int refinement_iterations_ = 0;
  double refinement_distance_ = 0.0;
  RobustResult robust_result_;
  RegistrationResult refinement_result_;
  std::size_t match_count_ = 0;
  Eigen::Matrix4d T_target_source_ = Eigen::Matrix4d::Identity();
  std::string reason_;
  FeatureRegistrationTimes times_;
};

}  // namespace certreg

#ifdef PCL_NO_PRECOMPILE
#include "certreg/pcl/impl/feature_registration.hpp"
#endif
