#pragma once

// certreg.icp: PCL's IterativeClosestPoint with the certified step, on numpy clouds.

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "arrays.hpp"
#include "certreg/registration.hpp"

namespace certreg::python {

struct IcpOptions {
  std::string metric = "plane";  // "plane" (target normals, estimated when not given) or "point"
  double max_distance = 1.0;     // correspondences farther apart are dropped
  int max_iterations = 50;
  double epsilon = 1e-8;  // PCL's transformation epsilon
  int normal_k = 20;      // neighbours of each target normal, when estimated
  Eigen::Matrix4d init = Eigen::Matrix4d::Identity();
};

/// One ICP step's certificate in brief, as certreg icp --json's steps.
struct IcpStep {
  std::size_t correspondences = 0;
  RegistrationStatus status = RegistrationStatus::kInvalidInput;
  double cost = 0.0;
  double relative_gap = 0.0;
  bool warm = false;
};

struct IcpOutcome {
  Eigen::Matrix4d T_target_source = Eigen::Matrix4d::Identity();  // the steps composed in double
  bool converged = false;
  std::string converged_reason;  // as certreg icp --json reports it
  int iterations = 0;
  int certified_steps = 0;
  int warm_steps = 0;
  double fitness = 0.0;  // PCL's fitness score within max_distance
  RegistrationResult final_certificate;
  std::vector<IcpStep> steps;
};

/// The source (N, 3) registered onto the target (M, 3) (target_normals (M, 3) when given);
/// ValueError for bad options or a non-finite point. The GIL is released while registering.
IcpOutcome runIcp(const DoubleArray& source, const DoubleArray& target,
                  const std::optional<DoubleArray>& target_normals, const IcpOptions& options);

}  // namespace certreg::python
