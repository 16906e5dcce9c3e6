// Certified registration of a few correspondences with the core library alone.
#include <Eigen/Geometry>
#include <certreg/registration.hpp>
#include <certreg/version.hpp>
#include <iostream>
#include <vector>

int main() {
  using certreg::Correspondence;
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Vector3d t(1.0, 2.0, 3.0);
  std::vector<Correspondence> correspondences;
  for (const Eigen::Vector3d& x : {Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0, 1, 0),
                                   Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(1, 1, 1)}) {
    correspondences.push_back(Correspondence::pointToPoint(x, R * x + t));
  }
  const certreg::RegistrationResult result = certreg::solve(correspondences);
  std::cout << "certreg " << CERTREG_VERSION << ": " << certreg::toString(result.status) << "\n"
            << result.T_target_source() << "\n";
  return result.certified() ? 0 : 1;
}
