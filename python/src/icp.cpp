#include "icp.hpp"

#include <pcl/features/normal_3d_omp.h>
#include <pcl/registration/icp.h>

#include <memory>
#include <string>

#include "certreg/pcl/transformation_estimation_certified.hpp"
#include "clouds.hpp"

namespace certreg::python {

IcpOutcome runIcp(const DoubleArray& source, const DoubleArray& target,
                  const std::optional<DoubleArray>& target_normals, const IcpOptions& options) {
  if (options.metric != "plane" && options.metric != "point") {
    throw py::value_error("metric must be \"plane\" or \"point\", got \"" + options.metric + "\"");
  }
  if (!(options.max_distance > 0.0) || !std::isfinite(options.max_distance)) {
    throw py::value_error("max_distance must be a positive finite number");
  }
  if (options.max_iterations < 1) throw py::value_error("max_iterations must be at least 1");
  if (options.normal_k < 3) throw py::value_error("normal_k must be at least 3");
  if (!options.init.allFinite() || !options.init.row(3).isApprox(Eigen::RowVector4d(0, 0, 0, 1)) ||
      !(options.init.topLeftCorner<3, 3>().transpose() * options.init.topLeftCorner<3, 3>())
           .isApprox(Eigen::Matrix3d::Identity(), 1e-6) ||
      options.init.topLeftCorner<3, 3>().determinant() <= 0.0) {
    throw py::value_error(
        "init must be a rigid 4 x 4 transform (R^T R = I within 1e-6, det R > 0)");
  }
  const Cloud::Ptr source_cloud = cloudOf(source, "source");
  const Cloud::Ptr target_cloud = cloudOf(target, "target");
  if (target_normals) {
    for (py::ssize_t k = 0; k < target_normals->shape(0); ++k) {
      (*target_cloud)[static_cast<std::size_t>(k)].getNormalVector3fMap() =
          Eigen::Map<const Eigen::Vector3d>(target_normals->data() + 3 * k).cast<float>();
    }
  }

  IcpOutcome outcome;
  outcome.T_target_source = options.init;
  {
    py::gil_scoped_release release;
    if (options.metric == "plane" && !target_normals) {
      pcl::NormalEstimationOMP<pcl::PointNormal, pcl::PointNormal> normals;
      normals.setInputCloud(target_cloud);
      normals.setKSearch(options.normal_k);
      normals.compute(*target_cloud);
    }
    using Estimator = TransformationEstimationCertified<pcl::PointNormal, pcl::PointNormal, float>;
    auto estimator = std::make_shared<Estimator>();
    estimator->setMetric(options.metric == "plane" ? Metric::kPointToPlane : Metric::kPointToPoint);
    // Each step composed in double as ICP composes it in float (final = step * final).
    const Estimator* step_estimator = estimator.get();  // the estimator holds the callback
    estimator->setCertificateCallback(
        [&outcome, step_estimator](const RegistrationResult& certificate) {
          ++outcome.iterations;
          outcome.steps.push_back({step_estimator->lastUsedCount(), certificate.status,
                                   certificate.cost, certificate.relative_gap,
                                   certificate.warm_started});
          outcome.certified_steps += certificate.certified() ? 1 : 0;
          outcome.warm_steps += certificate.warm_started ? 1 : 0;
          const Eigen::Matrix4d step = certificate.T_target_source();
          if (certificate.status != RegistrationStatus::kInvalidInput && step.allFinite()) {
            outcome.T_target_source = step * outcome.T_target_source;
          }
        });
    pcl::IterativeClosestPoint<pcl::PointNormal, pcl::PointNormal, float> icp;
    icp.setInputSource(source_cloud);
    icp.setInputTarget(target_cloud);
    icp.setMaximumIterations(options.max_iterations);
    icp.setMaxCorrespondenceDistance(options.max_distance);
    icp.setTransformationEpsilon(options.epsilon);
    icp.setTransformationEstimation(estimator);
    Cloud aligned;
    icp.align(aligned, options.init.cast<float>());
    outcome.converged = icp.hasConverged();
    outcome.converged_reason = convergenceReason(icp.getConvergeCriteria()->getConvergenceState());
    outcome.fitness = icp.getFitnessScore(options.max_distance * options.max_distance);
    outcome.final_certificate = estimator->lastCertificate();
  }
  return outcome;
}

}  // namespace certreg::python
