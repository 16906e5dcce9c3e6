#pragma once

#include <nlohmann/json.hpp>

#include "certreg/registration.hpp"

namespace certreg::app {

/// The certificate keys of the CLI's JSON: status, rotation (3x3 row-major), translation, cost,
/// lower_bound, relative_gap, min_eigenvalue, second_eigenvalue, m_hat, iterations,
/// solve_time_us, relaxation, and error when the result is not certified and says why.
nlohmann::json certificateJson(const RegistrationResult& result);

/// A 4x4 matrix as row-major nested arrays.
nlohmann::json matrixJson(const Eigen::Matrix4d& matrix);

}  // namespace certreg::app
