// PCL's ICP with the certified estimator swapped in, on a small synthetic cloud; then again with
// like-to-like correspondences (each point matched to the nearest of its own primitive type).
#include <pcl/point_types.h>
#include <pcl/registration/icp.h>

#include <certreg/pcl/correspondence_estimation_by_primitive.hpp>
#include <certreg/pcl/primitives.hpp>
#include <certreg/pcl/transformation_estimation_certified.hpp>
#include <iostream>
#include <random>

int main() {
  using Cloud = pcl::PointCloud<pcl::PointXYZ>;
  auto target = std::make_shared<Cloud>();
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> uniform(-1.0f, 1.0f);
  for (int i = 0; i < 500; ++i) target->emplace_back(uniform(rng), uniform(rng), uniform(rng));
  Eigen::Affine3f T = Eigen::Affine3f::Identity();
  T.rotate(Eigen::AngleAxisf(0.05f, Eigen::Vector3f::UnitZ()));
  auto source = std::make_shared<Cloud>();
  for (const auto& p : *target) {
    const Eigen::Vector3f q = T.inverse() * p.getVector3fMap();
    source->emplace_back(q.x(), q.y(), q.z());
  }
  pcl::IterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> icp;
  auto estimator =
      std::make_shared<certreg::TransformationEstimationCertified<pcl::PointXYZ, pcl::PointXYZ>>();
  icp.setTransformationEstimation(estimator);
  icp.setInputSource(source);
  icp.setInputTarget(target);
  Cloud aligned;
  icp.align(aligned);
  std::cout << "converged " << icp.hasConverged() << ", last step "
            << certreg::toString(estimator->lastCertificate().status) << "\n"
            << icp.getFinalTransformation() << "\n";
  const bool nearest_ok = icp.hasConverged() && estimator->lastCertificate().certified();

  auto matching = std::make_shared<
      certreg::CorrespondenceEstimationByPrimitive<pcl::PointXYZ, pcl::PointXYZ>>();
  matching->setSourcePrimitives(certreg::classifyPrimitives(*source));
  matching->setTargetPrimitives(certreg::classifyPrimitives(*target));
  icp.setCorrespondenceEstimation(matching);
  icp.align(aligned);
  std::cout << "like-to-like: converged " << icp.hasConverged() << ", last step "
            << certreg::toString(estimator->lastCertificate().status) << "\n";
  return nearest_ok && icp.hasConverged() && estimator->lastCertificate().certified() ? 0 : 1;
}
