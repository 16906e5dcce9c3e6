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

/// `text` with every byte that is not part of printable UTF-8 (invalid sequences, control
/// characters) written as \xNN, so that messages quoting a file's bytes stay readable and valid.
std::string printable(const std::string& text);

/// One line of JSON; any invalid UTF-8 left in its strings is replaced, never thrown on.
std::string jsonLine(const nlohmann::json& value);

/// A 4x4 matrix as row-major nested arrays.
nlohmann::json matrixJson(const Eigen::Matrix4d& matrix);

}  // namespace certreg::app
