#pragma once

#include <pcl/common/point_tests.h>
#include <pcl/point_types.h>

#include <chrono>
#include <cmath>
#include <optional>
#include <string>

#include "certreg/pcl/transformation_estimation_certified.hpp"
#include "certreg/quadratic_form.hpp"

namespace certreg {

namespace detail {

// Point-to-plane terms gathered in blocks for QuadraticFormAccumulator::addPointToPlanes, whose
// batch kernel sums them about four times faster than addPointToPlane one at a time.
class PlaneBlock {
 public:
  static constexpr Eigen::Index kTerms = 256;

  // One term; the block must not be full (flush it when full() says so).
  void add(const Eigen::Vector3d& x, const Eigen::Vector3d& y, const Eigen::Vector3d& normal,
           double weight) {
    x_.col(size_) = x;
    y_.col(size_) = y;
    normals_.col(size_) = normal;
    weights_(size_) = weight;
    ++size_;
  }
  bool full() const { return size_ == kTerms; }

  void flush(QuadraticFormAccumulator& accumulator) {
    if (size_ == 0) return;
    accumulator.addPointToPlanes(x_.leftCols(size_), y_.leftCols(size_), normals_.leftCols(size_),
                                 weights_.head(size_));
    size_ = 0;
  }

 private:
  Eigen::Matrix<double, 3, kTerms> x_, y_, normals_;
  Eigen::Matrix<double, kTerms, 1> weights_;
  Eigen::Index size_ = 0;
};

}  // namespace detail

template <typename PointSource, typename PointTarget, typename Scalar>
TransformationEstimationCertified<PointSource, PointTarget, Scalar>::
    TransformationEstimationCertified(const RegistrationSettings& settings)
    : settings_(settings), registration_(settings) {}

template <typename PointSource, typename PointTarget, typename Scalar>
Metric TransformationEstimationCertified<PointSource, PointTarget, Scalar>::metric() const {
  if (metric_ != Metric::kDefault) return metric_;
  return pcl::traits::has_normal_v<PointTarget> ? Metric::kPointToPlane : Metric::kPointToPoint;
}

template <typename PointSource, typename PointTarget, typename Scalar>
RegistrationResult
TransformationEstimationCertified<PointSource, PointTarget, Scalar>::lastCertificate() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return last_certificate_;
}

template <typename PointSource, typename PointTarget, typename Scalar>
void TransformationEstimationCertified<PointSource, PointTarget, Scalar>::setNoiseBound(double c) {
  if (c == 0.0) {
    clearRobust();
    return;
  }
  RobustSettings settings;
  settings.noise_bound = c;
  settings.registration = settings_;
  setRobustSettings(settings);
}

template <typename PointSource, typename PointTarget, typename Scalar>
void TransformationEstimationCertified<PointSource, PointTarget, Scalar>::setRobustSettings(
    const RobustSettings& settings) {
  std::lock_guard<std::mutex> lock(mutex_);
  robust_.emplace(settings);
}

template <typename PointSource, typename PointTarget, typename Scalar>
void TransformationEstimationCertified<PointSource, PointTarget, Scalar>::clearRobust() {
  std::lock_guard<std::mutex> lock(mutex_);
  robust_.reset();
}

template <typename PointSource, typename PointTarget, typename Scalar>
RobustResult TransformationEstimationCertified<PointSource, PointTarget, Scalar>::lastRobustResult()
    const {
  std::lock_guard<std::mutex> lock(mutex_);
  return last_robust_;
}

template <typename PointSource, typename PointTarget, typename Scalar>
std::size_t TransformationEstimationCertified<PointSource, PointTarget, Scalar>::lastUsedCount()
    const {
  std::lock_guard<std::mutex> lock(mutex_);
  return last_used_;
}

template <typename PointSource, typename PointTarget, typename Scalar>
std::size_t TransformationEstimationCertified<PointSource, PointTarget, Scalar>::lastSkippedCount()
    const {
  std::lock_guard<std::mutex> lock(mutex_);
  return last_skipped_;
}

template <typename PointSource, typename PointTarget, typename Scalar>
double TransformationEstimationCertified<PointSource, PointTarget, Scalar>::lastEstimateTimeUs()
    const {
  std::lock_guard<std::mutex> lock(mutex_);
  return last_estimate_time_us_;
}

template <typename PointSource, typename PointTarget, typename Scalar>
void TransformationEstimationCertified<PointSource, PointTarget, Scalar>::
    estimateRigidTransformation(const pcl::PointCloud<PointSource>& cloud_src,
                                const pcl::PointCloud<PointTarget>& cloud_tgt,
                                Matrix4& transformation_matrix) const {
  if (cloud_src.size() != cloud_tgt.size()) {
    estimate(cloud_src, cloud_tgt, 0, noPair, transformation_matrix,
             "source and target clouds differ in size (" + std::to_string(cloud_src.size()) +
                 " and " + std::to_string(cloud_tgt.size()) + " points)");
    return;
  }
  estimate(
      cloud_src, cloud_tgt, cloud_src.size(),
      [](std::size_t i) {
        return Pair{i, i, 1.0};
      },
      transformation_matrix, "");
}

template <typename PointSource, typename PointTarget, typename Scalar>
void TransformationEstimationCertified<PointSource, PointTarget, Scalar>::
    estimateRigidTransformation(const pcl::PointCloud<PointSource>& cloud_src,
                                const pcl::Indices& indices_src,
                                const pcl::PointCloud<PointTarget>& cloud_tgt,
                                Matrix4& transformation_matrix) const {
  if (indices_src.size() != cloud_tgt.size()) {
    estimate(cloud_src, cloud_tgt, 0, noPair, transformation_matrix,
             "source indices and target cloud differ in size (" +
                 std::to_string(indices_src.size()) + " and " + std::to_string(cloud_tgt.size()) +
                 ")");
    return;
  }
  estimate(
      cloud_src, cloud_tgt, indices_src.size(),
      [&](std::size_t i) {
        return Pair{static_cast<std::size_t>(indices_src[i]), i, 1.0};
      },
      transformation_matrix, "");
}

template <typename PointSource, typename PointTarget, typename Scalar>
void TransformationEstimationCertified<PointSource, PointTarget, Scalar>::
    estimateRigidTransformation(const pcl::PointCloud<PointSource>& cloud_src,
                                const pcl::Indices& indices_src,
                                const pcl::PointCloud<PointTarget>& cloud_tgt,
                                const pcl::Indices& indices_tgt,
                                Matrix4& transformation_matrix) const {
  if (indices_src.size() != indices_tgt.size()) {
    estimate(cloud_src, cloud_tgt, 0, noPair, transformation_matrix,
             "source and target indices differ in size (" + std::to_string(indices_src.size()) +
                 " and " + std::to_string(indices_tgt.size()) + ")");
    return;
  }
  estimate(
      cloud_src, cloud_tgt, indices_src.size(),
      [&](std::size_t i) {
        return Pair{static_cast<std::size_t>(indices_src[i]),
                    static_cast<std::size_t>(indices_tgt[i]), 1.0};
      },
      transformation_matrix, "");
}

template <typename PointSource, typename PointTarget, typename Scalar>
void TransformationEstimationCertified<PointSource, PointTarget, Scalar>::
    estimateRigidTransformation(const pcl::PointCloud<PointSource>& cloud_src,
                                const pcl::PointCloud<PointTarget>& cloud_tgt,
                                const pcl::Correspondences& correspondences,
                                Matrix4& transformation_matrix) const {
  estimate(
      cloud_src, cloud_tgt, correspondences.size(),
      [&](std::size_t i) {
        const pcl::Correspondence& c = correspondences[i];
        return Pair{static_cast<std::size_t>(c.index_query),
                    static_cast<std::size_t>(c.index_match),
                    use_correspondence_weights_ ? static_cast<double>(c.weight) : 1.0};
      },
      transformation_matrix, "");
}

template <typename PointSource, typename PointTarget, typename Scalar>
template <typename PairAt>
void TransformationEstimationCertified<PointSource, PointTarget, Scalar>::estimate(
    const pcl::PointCloud<PointSource>& cloud_src, const pcl::PointCloud<PointTarget>& cloud_tgt,
    std::size_t count, const PairAt& pair_at, Matrix4& transformation_matrix,
    const std::string& input_error) const {
  const auto start = std::chrono::steady_clock::now();
  RegistrationResult result;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    last_used_ = 0;
    last_skipped_ = 0;
    last_robust_ = RobustResult();
    if (input_error.empty()) {
      result = solvePairs(cloud_src, cloud_tgt, count, pair_at);
    } else {
      result.relaxation = settings_.relaxation;
      result.reason = input_error;
    }
    last_certificate_ = result;
    last_estimate_time_us_ =
        std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start).count();
  }
  const Eigen::Matrix4d T = result.T_target_source();
  transformation_matrix = (result.status != RegistrationStatus::kInvalidInput && T.allFinite())
                              ? Matrix4(T.cast<Scalar>())
                              : Matrix4::Identity();
  if (callback_) callback_(result);
}

template <typename PointSource, typename PointTarget, typename Scalar>
template <typename PairAt>
RegistrationResult TransformationEstimationCertified<PointSource, PointTarget, Scalar>::solvePairs(
    const pcl::PointCloud<PointSource>& cloud_src, const pcl::PointCloud<PointTarget>& cloud_tgt,
    std::size_t count, const PairAt& pair_at) const {
  RegistrationResult invalid;
  invalid.relaxation = settings_.relaxation;
  auto reject = [&](std::string reason, std::optional<std::size_t> index = std::nullopt) {
    invalid.reason = std::move(reason);
    invalid.offending_index = index;
    return invalid;
  };
  const Metric used_metric = metric();
  if (count == 0) return reject("no correspondences");
  if (used_metric == Metric::kPointToPlane && !pcl::traits::has_normal_v<PointTarget>) {
    return reject("point-to-plane needs target normals: the target point type has none");
  }
  if (used_metric == Metric::kMixed &&
      (!target_primitives_ || target_primitives_->size() != cloud_tgt.size())) {
    return reject(
        "mixed metric: " + std::to_string(target_primitives_ ? target_primitives_->size() : 0) +
        " target primitives for a target cloud of " + std::to_string(cloud_tgt.size()) + " points");
  }
  if (used_metric == Metric::kMixed) {
    const double type_weights[] = {mixed_weights_.plane, mixed_weights_.line, mixed_weights_.point};
    for (const double weight : type_weights) {
      if (!(std::isfinite(weight) && weight >= 0.0)) {
        return reject("mixed weights must be finite and non-negative");
      }
    }
  }
  if (!weights_.empty() && weights_.size() != count) {
    return reject("weights: " + std::to_string(weights_.size()) + " given for " +
                  std::to_string(count) + " correspondences");
  }

  // One pass: what each pair is (skipping non-finite data), straight into the quadratic form
  // (eq. 9). The data are centred on the first usable pair, which lies within the data's
  // extent as conditioning needs (notes sec. 3); the difference of two floats within a factor
  // 2^29 of each other is exact in double.
  struct Term {
    Eigen::Vector3d x, y, direction;
    PrimitiveType type;
    double weight;
  };
  std::optional<QuadraticFormAccumulator> accumulator;
  detail::PlaneBlock planes;                 // the plane terms, summed a block at a time
  std::vector<Correspondence> robust_input;  // robust mode: the used terms ...
  std::vector<std::size_t> robust_pair;      // ... and the pair each came from
  std::size_t used = 0;
  std::size_t skipped = 0;
  for (std::size_t k = 0; k < count; ++k) {
    const Pair pair = pair_at(k);
    if (pair.source >= cloud_src.size() || pair.target >= cloud_tgt.size()) {
      return reject("index out of range", k);
    }
    const double weight = pair.weight * (weights_.empty() ? 1.0 : weights_[k]);
    if (!std::isfinite(weight)) return reject("non-finite value", k);
    if (weight < 0.0) return reject("negative weight", k);
    const PointSource& source = cloud_src[pair.source];
    const PointTarget& target = cloud_tgt[pair.target];
    Term term{source.getVector3fMap().template cast<double>(),
              target.getVector3fMap().template cast<double>(), Eigen::Vector3d::Zero(),
              PrimitiveType::kPoint, weight};
    if (used_metric == Metric::kPointToPlane) {
      if constexpr (pcl::traits::has_normal_v<PointTarget>) {
        term.type = PrimitiveType::kPlane;
        term.direction = target.getNormalVector3fMap().template cast<double>();
      }
    } else if (used_metric == Metric::kMixed) {
      const PointPrimitive& primitive = (*target_primitives_)[pair.target];
      term.type = primitive.type;
      term.direction = primitive.direction.template cast<double>();
      term.weight *= term.type == PrimitiveType::kPlane  ? mixed_weights_.plane
                     : term.type == PrimitiveType::kLine ? mixed_weights_.line
                                                         : mixed_weights_.point;
    }
    const bool needs_direction = term.type != PrimitiveType::kPoint;
    const double squared_norm = term.direction.squaredNorm();  // floats: no overflow in double
    if (!term.x.allFinite() || !term.y.allFinite() ||
        (needs_direction && !(std::isfinite(squared_norm) && squared_norm > 0.0))) {
      ++skipped;
      continue;
    }
    ++used;
    if (robust_) {
      robust_input.push_back(
          term.type == PrimitiveType::kPoint
              ? Correspondence::pointToPoint(term.x, term.y, term.weight)
          : term.type == PrimitiveType::kLine
              ? Correspondence::pointToLine(term.x, term.y, term.direction, term.weight)
              : Correspondence::pointToPlane(term.x, term.y, term.direction, term.weight));
      robust_pair.push_back(k);
      continue;
    }
    if (!accumulator) accumulator.emplace(term.x, term.y);
    switch (term.type) {
      case PrimitiveType::kPoint:
        accumulator->addPointToPoint(term.x, term.y, term.weight);
        break;
      case PrimitiveType::kLine:
        accumulator->addPointToLine(term.x, term.y,
                                    term.direction * (1.0 / std::sqrt(squared_norm)), term.weight);
        break;
      case PrimitiveType::kPlane:
        planes.add(term.x, term.y, term.direction, term.weight / squared_norm);
        if (planes.full()) planes.flush(*accumulator);
        break;
    }
  }
  if (accumulator) planes.flush(*accumulator);
  last_used_ = used;
  last_skipped_ = skipped;
  if (robust_ && !robust_input.empty()) return solveRobust(robust_input, robust_pair);
  if (!accumulator) {
    return reject("no finite correspondences (" + std::to_string(skipped) + " skipped)");
  }
  return warm_start_ ? registration_.solve(accumulator->form(), last_certificate_)
                     : registration_.solve(accumulator->form());
}

template <typename PointSource, typename PointTarget, typename Scalar>
RegistrationResult TransformationEstimationCertified<PointSource, PointTarget, Scalar>::solveRobust(
    const std::vector<Correspondence>& correspondences,
    const std::vector<std::size_t>& pair_of) const {
  last_robust_ = robust_->solve(correspondences);
  if (last_robust_.offending_index)
    last_robust_.offending_index = pair_of[*last_robust_.offending_index];
  for (std::size_t& i : last_robust_.inliers) i = pair_of[i];
  return last_robust_.asRegistrationResult();
}

}  // namespace certreg
