#pragma once

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <Eigen/Core>
#include <cstddef>
#include <string>

#include "certreg/pcl/feature_registration.hpp"

namespace certreg {

/// The pipeline of alignClouds. A length of 0 is derived: the voxel from the clouds (the larger
/// bounding-box diagonal / 40), the others in voxels.
struct CloudAlignmentSettings {
  double voxel = 0.0;           ///< downsampling voxel
  double normal_radius = 0.0;   ///< normals from the neighbours within; 0: 2 voxels
  double feature_radius = 0.0;  ///< FPFH radius; 0: 5 voxels
  double noise_bound = 0.0;     ///< largest distance of an inlier match; 0: 1.5 voxels
  FeatureMatching matching = FeatureMatching::kMutual;
  int k_best = 3;             ///< target features per source feature with kKBest
  int icp_iterations = 30;    ///< ICP with the certified step afterwards; 0: none
  double icp_distance = 0.0;  ///< ICP correspondence distance at most; 0: 1.5 voxels
};

/// Where alignClouds spent its time, in milliseconds.
struct CloudAlignmentTimes {
  double downsample_ms = 0.0;
  double normals_ms = 0.0;
  double features_ms = 0.0;
  double matching_ms = 0.0;
  double robust_ms = 0.0;
  double icp_ms = 0.0;
};

struct CloudAlignmentResult {
  Eigen::Matrix4d T_target_source = Eigen::Matrix4d::Identity();
  /// The robust estimate certified and, with ICP, ICP converged (FeatureRegistration).
  bool converged = false;
  std::string reason;               ///< why not converged; empty when converged
  CloudAlignmentSettings settings;  ///< as used: every length resolved
  double diagonal = 0.0;          ///< the larger bounding-box diagonal of the clouds' finite points
  std::size_t source_points = 0;  ///< after downsampling, with a normal
  std::size_t target_points = 0;
  std::size_t downsampled_source_points = 0;
  std::size_t downsampled_target_points = 0;
  std::size_t matches = 0;
  /// The robust estimate; status kInvalidInput when there was none (reason says why).
  RobustResult robust;
  /// The last ICP step's certificate, or the robust estimate's without ICP.
  RegistrationResult final_certificate;
  CloudAlignmentTimes times;
};

/// Global registration of two clouds with no initial guess: the finite points voxel-downsampled,
/// normals, FPFH features, matches, the robust certified estimate (FeatureRegistration), ICP with
/// the certified step. The settings' lengths must be 0 or positive and finite.
CloudAlignmentResult alignClouds(const pcl::PointCloud<pcl::PointNormal>& source,
                                 const pcl::PointCloud<pcl::PointNormal>& target,
                                 const CloudAlignmentSettings& settings = {});

}  // namespace certreg
