#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "certreg/registration.hpp"

namespace certreg::app {

/// The certificate keys of the CLI's JSON: status, rotation (3x3 row-major), translation, cost,
/// lower_bound, absolute_gap, relative_gap, certified_by, min_eigenvalue, second_eigenvalue, m_hat,
/// iterations, solve_time_us, relaxation, and error when the result is not certified and says why.
nlohmann::json certificateJson(const RegistrationResult& result);

/// The gap as the certificate's test saw it: "absolute gap G (floor)" when the absolute floor
/// certified the pose, else "relative gap G".
std::string gapSummary(const RegistrationResult& result);

/// A 4x4 matrix as row-major nested arrays.
nlohmann::json matrixJson(const Eigen::Matrix4d& matrix);

}  // namespace certreg::app
