#pragma once

#include <pcl/correspondence.h>
#include <pcl/point_cloud.h>
#include <pcl/registration/default_convergence_criteria.h>
#include <pcl/registration/transformation_estimation.h>

#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "certreg/pcl/primitives.hpp"
#include "certreg/registration.hpp"
#include "certreg/robust_registration.hpp"

namespace certreg {

/// Why PCL's ICP stopped (icp.getConvergeCriteria()->getConvergenceState()), as certreg icp
/// reports it: "transformation_epsilon", "absolute_mse", "relative_mse", "iteration_cap",
/// "iteration_cap_without_convergence", "not_enough_correspondences" or "not_converged".
const char* convergenceReason(
    pcl::registration::DefaultConvergenceCriteria<float>::ConvergenceState state);

/// Which distance the estimator minimises.
enum class Metric {
  kDefault,       // point-to-plane when the target point type has normals, else point-to-point
  kPointToPoint,  // ||R x + t - y||^2
  kPointToPlane,  // (n^T (R x + t - y))^2 with the target's normals
  kMixed,         // per target point, the primitive given by setTargetPrimitives
};

const char* toString(Metric metric);

/// The mixed metric's weight of each term by the target primitive's type, applied on top of the
/// correspondence weights. The default divides each term by its codimension (plane 1, line 2,
/// point 3): under isotropic noise every term then has the same expected cost, so the few edge
/// and corner terms do not pull harder than the planes around them (the README's basin sweep).
/// All 1: each term its plain squared distance. Finite and >= 0.
struct MixedWeights {
  double plane = 1.0;
  double line = 1.0 / 2.0;
  double point = 1.0 / 3.0;
};

/// A drop-in pcl::registration::TransformationEstimation that returns the globally optimal rigid
/// transform of the correspondences, with a certificate (Briales & Gonzalez-Jimenez, CVPR 2017).
/// Inside ICP it is called once per iteration with the source already moved by the current
/// estimate, and returns the step.
///
/// Non-finite points, and for point-to-plane non-finite or zero normals, are skipped. Invalid
/// input (no usable correspondence, m_hat < 7, misaligned weights or primitives, indices out of
/// range) gives the identity; degenerate input gives the best valid pose the solver found. The
/// output matrix is always set, and lastCertificate() says why.
///
/// Robust mode (setNoiseBound or setRobustSettings): each estimate runs GNC-TLS over the
/// correspondences (certreg::RobustRegistration) and returns the certified least-squares pose of
/// the inliers it finds, so that an ICP loop on partially overlapping scans needs no
/// correspondence rejector; lastCertificate() is then the inliers' certificate and
/// lastRobustResult() holds the inliers.
///
/// Warm starts (on by default, setWarmStart): each least-squares estimate is first certified
/// from the last one's multipliers (Registration::solve with a warm start), which skips the SDP
/// for most steps of a converging ICP loop (lastCertificate().warm_started); it returns what the
/// cold solve would certify.
///
/// Thread safety: the PCL interface is const, but an instance keeps the solver workspace and the
/// last certificate; calls on one instance are serialised by a mutex (safe, not parallel). Use
/// one instance per thread to run registrations in parallel. The callback runs on the calling
/// thread, after the lock is released.
template <typename PointSource, typename PointTarget, typename Scalar = float>
class TransformationEstimationCertified
    : public pcl::registration::TransformationEstimation<PointSource, PointTarget, Scalar> {
 public:
  using Base = pcl::registration::TransformationEstimation<PointSource, PointTarget, Scalar>;
  using Matrix4 = typename Base::Matrix4;
  using Ptr = std::shared_ptr<TransformationEstimationCertified>;
  using ConstPtr = std::shared_ptr<const TransformationEstimationCertified>;
  using CertificateCallback = std::function<void(const RegistrationResult&)>;

  explicit TransformationEstimationCertified(const RegistrationSettings& settings = {});

  void estimateRigidTransformation(const pcl::PointCloud<PointSource>& cloud_src,
                                   const pcl::PointCloud<PointTarget>& cloud_tgt,
                                   Matrix4& transformation_matrix) const override;
  void estimateRigidTransformation(const pcl::PointCloud<PointSource>& cloud_src,
                                   const pcl::Indices& indices_src,
                                   const pcl::PointCloud<PointTarget>& cloud_tgt,
                                   Matrix4& transformation_matrix) const override;
  void estimateRigidTransformation(const pcl::PointCloud<PointSource>& cloud_src,
                                   const pcl::Indices& indices_src,
                                   const pcl::PointCloud<PointTarget>& cloud_tgt,
                                   const pcl::Indices& indices_tgt,
                                   Matrix4& transformation_matrix) const override;
  void estimateRigidTransformation(const pcl::PointCloud<PointSource>& cloud_src,
                                   const pcl::PointCloud<PointTarget>& cloud_tgt,
                                   const pcl::Correspondences& correspondences,
                                   Matrix4& transformation_matrix) const override;

  void setMetric(Metric metric) { metric_ = metric; }
  /// The metric in use: kDefault resolved for the target point type.
  Metric metric() const;

  /// Per target point (indexed like the target cloud), the primitive it stands for, for the
  /// mixed metric; see classifyPrimitives.
  void setTargetPrimitives(std::shared_ptr<const std::vector<PointPrimitive>> primitives) {
    target_primitives_ = std::move(primitives);
  }
  /// The same from a vector, for example setTargetPrimitives(classifyPrimitives(*target)).
  void setTargetPrimitives(std::vector<PointPrimitive> primitives) {
    target_primitives_ = std::make_shared<const std::vector<PointPrimitive>>(std::move(primitives));
  }

  void setMixedWeights(const MixedWeights& weights) { mixed_weights_ = weights; }
  const MixedWeights& mixedWeights() const { return mixed_weights_; }

  /// Weights (>= 0, finite) aligned with the correspondences of the following calls: the
  /// pcl::Correspondences entries, the index lists, or the points. Empty: all 1.
  void setWeights(std::vector<double> weights) { weights_ = std::move(weights); }

  /// Opt-in: read pcl::Correspondence::weight as a weight. Off by default, because inside ICP
  /// that field (a union with `distance`) holds the squared nearest-neighbour distance.
  void setUseCorrespondenceWeights(bool use) { use_correspondence_weights_ = use; }

  /// Robust mode with noise bound c (> 0, finite; in the clouds' units): a correspondence is an
  /// inlier when its distance is at most c. 0 (the default) is plain least squares.
  void setNoiseBound(double c);
  /// Robust mode with every GNC setting (noise_bound or noise_bounds must be set; noise_bounds
  /// aligned with the correspondences of the following calls).
  void setRobustSettings(const RobustSettings& settings);
  /// Plain least squares again.
  void clearRobust();
  bool robust() const { return robust_.has_value(); }

  /// Whether least-squares estimates start from the last certificate (default on).
  void setWarmStart(bool warm_start) { warm_start_ = warm_start; }
  bool warmStart() const { return warm_start_; }

  /// Called with every certificate, for example to log each ICP step.
  void setCertificateCallback(CertificateCallback callback) { callback_ = std::move(callback); }

  /// The certificate of the last call (status, cost, bound, gap, ...; certified()).
  RegistrationResult lastCertificate() const;
  /// Robust mode: the last call's result; its inliers index the call's correspondences (the
  /// pcl::Correspondences entries, the index lists, or the points), skipped ones excluded.
  RobustResult lastRobustResult() const;
  /// Correspondences the last call used, and those it skipped (non-finite point or normal,
  /// zero normal).
  std::size_t lastUsedCount() const;
  std::size_t lastSkippedCount() const;
  /// The last estimate's whole time in microseconds: the correspondences accumulated into the
  /// quadratic form, and the solve (whose own time is lastCertificate().solve_time_us).
  double lastEstimateTimeUs() const;

  const RegistrationSettings& settings() const { return settings_; }

 private:
  struct Pair {
    std::size_t source;
    std::size_t target;
    double weight;
  };
  /// Solves the pairs pair_at(0 .. count - 1) (or reports input_error when not empty), records
  /// the certificate, sets the matrix. pair_at(k) returns the Pair k: no copy of the pairs.
  template <typename PairAt>
  void estimate(const pcl::PointCloud<PointSource>& cloud_src,
                const pcl::PointCloud<PointTarget>& cloud_tgt, std::size_t count,
                const PairAt& pair_at, Matrix4& transformation_matrix,
                const std::string& input_error) const;
  template <typename PairAt>
  RegistrationResult solvePairs(const pcl::PointCloud<PointSource>& cloud_src,
                                const pcl::PointCloud<PointTarget>& cloud_tgt, std::size_t count,
                                const PairAt& pair_at) const;
  /// Robust mode: GNC-TLS on the used terms; pair_of maps each to its pair index.
  RegistrationResult solveRobust(const std::vector<Correspondence>& correspondences,
                                 const std::vector<std::size_t>& pair_of) const;
  /// For the input errors found before any pair is read.
  static Pair noPair(std::size_t) { return {0, 0, 0.0}; }

  RegistrationSettings settings_;
  Metric metric_ = Metric::kDefault;
  std::shared_ptr<const std::vector<PointPrimitive>> target_primitives_;
  MixedWeights mixed_weights_;
  std::vector<double> weights_;
  bool use_correspondence_weights_ = false;
  CertificateCallback callback_;

  mutable std::mutex mutex_;  ///< guards the members below
  mutable Registration registration_;
  bool warm_start_ = true;
  mutable std::optional<RobustRegistration> robust_;
  mutable RobustResult last_robust_;
  mutable RegistrationResult last_certificate_;
  mutable std::size_t last_used_ = 0;
  mutable std::size_t last_skipped_ = 0;
  mutable double last_estimate_time_us_ = 0.0;
};

}  // namespace certreg

#ifdef PCL_NO_PRECOMPILE
#include "certreg/pcl/impl/transformation_estimation_certified.hpp"
#endif
