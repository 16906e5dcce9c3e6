#pragma once

#include <pcl/registration/correspondence_estimation.h>
#include <pcl/search/kdtree.h>

#include <array>
#include <memory>
#include <type_traits>
#include <vector>

#include "certreg/pcl/primitives.hpp"

namespace certreg {

/// Like-to-like correspondences for ICP: each source point is matched to the nearest target
/// point of the same primitive type (plane to plane, line to line, point to point), the matching
/// of feature-based odometry, instead of to the nearest target point of any type. Both clouds
/// carry labels (classifyPrimitives), indexed like the clouds; the source labels are read for
/// their type only, so labels computed once on the unmoved source stay valid as ICP moves it.
///
/// A drop-in pcl::registration::CorrespondenceEstimationBase
/// (IterativeClosestPoint::setCorrespondenceEstimation), honouring the source and target
/// indices and the maximum distance; correspondences carry the squared distance, as PCL's do.
/// Source points whose type has no target point, and non-finite source points, get none.
/// Missing labels, or labels not indexed like their cloud, give no correspondences and a
/// PCL_ERROR naming the mismatch (ICP then stops: not enough correspondences).
/// Source and target share one point type: PCL 1.13's base class does not build otherwise.
/// Not thread-safe: the per-type target trees are rebuilt when the target, its indices or its
/// labels change; the reciprocal search builds per-type source trees on every call (inside ICP
/// the source moves every iteration).
template <typename PointSource, typename PointTarget, typename Scalar = float>
class CorrespondenceEstimationByPrimitive
    : public pcl::registration::CorrespondenceEstimationBase<PointSource, PointTarget, Scalar> {
 public:
  using Base = pcl::registration::CorrespondenceEstimationBase<PointSource, PointTarget, Scalar>;
  static_assert(std::is_same_v<PointSource, PointTarget>,
                "source and target of one point type (PCL 1.13's base class requires it)");
  using Ptr = std::shared_ptr<CorrespondenceEstimationByPrimitive>;
  using ConstPtr = std::shared_ptr<const CorrespondenceEstimationByPrimitive>;
  using Labels = std::shared_ptr<const std::vector<PointPrimitive>>;

  CorrespondenceEstimationByPrimitive() {
    Base::corr_name_ = "CorrespondenceEstimationByPrimitive";
  }

  void setSourcePrimitives(Labels primitives) { source_primitives_ = std::move(primitives); }
  void setTargetPrimitives(Labels primitives) {
    target_primitives_ = std::move(primitives);
    target_trees_valid_ = false;
  }
  /// The same from vectors, for example setSourcePrimitives(classifyPrimitives(*source)).
  void setSourcePrimitives(std::vector<PointPrimitive> primitives) {
    setSourcePrimitives(std::make_shared<const std::vector<PointPrimitive>>(std::move(primitives)));
  }
  void setTargetPrimitives(std::vector<PointPrimitive> primitives) {
    setTargetPrimitives(std::make_shared<const std::vector<PointPrimitive>>(std::move(primitives)));
  }

  void determineCorrespondences(pcl::Correspondences& correspondences,
                                double max_distance) override {
    collect(correspondences, max_distance, false, "determineCorrespondences");
  }
  /// Pairs that are each other's nearest point of their type.
  void determineReciprocalCorrespondences(pcl::Correspondences& correspondences,
                                          double max_distance) override {
    collect(correspondences, max_distance, true, "determineReciprocalCorrespondences");
  }

  typename Base::Ptr clone() const override {
    return std::make_shared<CorrespondenceEstimationByPrimitive>(*this);
  }

 private:
  static constexpr int kTypes = 3;  // indexed by PrimitiveType
  template <typename PointT>
  using TreePtr = typename pcl::search::KdTree<PointT>::Ptr;

  // Validates both clouds' labels and (re)builds the per-type target trees when needed;
  // false (after a PCL_ERROR): no correspondences.
  bool prepare(const char* caller);
  void buildSourceTrees();
  // Each source point with the nearest target point of its type within max_distance, when
  // `reciprocal` only if that source point is the target point's nearest of the type too.
  void collect(pcl::Correspondences& correspondences, double max_distance, bool reciprocal,
               const char* caller);
  // The nearest target point of the source point's type, through the caller's buffers.
  bool nearestTarget(pcl::index_t source_index, pcl::Indices& found,
                     std::vector<float>& squared_distances) const;

  Labels source_primitives_;
  Labels target_primitives_;
  std::array<TreePtr<PointTarget>, kTypes> target_trees_;
  std::array<TreePtr<PointSource>, kTypes> source_trees_;
  bool target_trees_valid_ = false;
};

}  // namespace certreg

#ifdef PCL_NO_PRECOMPILE
#include "certreg/pcl/impl/correspondence_estimation_by_primitive.hpp"
#endif
