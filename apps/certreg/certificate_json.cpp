#include "certificate_json.hpp"

#include <cstdio>

namespace certreg::app {

nlohmann::json certificateJson(const RegistrationResult& result) {
  nlohmann::json rotation = nlohmann::json::array();
  for (int i = 0; i < 3; ++i) {
    rotation.push_back(
        {result.R_target_source(i, 0), result.R_target_source(i, 1), result.R_target_source(i, 2)});
  }
  nlohmann::json out = {
      {"status", toString(result.status)},
      {"rotation", rotation},
      {"translation",
       {result.t_target_source.x(), result.t_target_source.y(), result.t_target_source.z()}},
      {"cost", result.cost},
      {"lower_bound", result.lower_bound},
      {"absolute_gap", result.absolute_gap},
      {"relative_gap", result.relative_gap},
      {"certified_by", toString(result.certified_by)},
      {"min_eigenvalue", result.min_eigenvalue},
      {"second_eigenvalue", result.second_eigenvalue},
      {"m_hat", result.effective_count},
      {"iterations", result.iterations},
      {"solve_time_us", result.solve_time_us},
      {"relaxation", toString(result.relaxation)},
  };
  if (!result.reason.empty() && !result.certified()) out["error"] = result.message();
  return out;
}

std::string gapSummary(const RegistrationResult& result) {
  char text[80];
  if (result.certified_by == CertifiedBy::kAbsoluteFloor) {
    std::snprintf(text, sizeof text, "absolute gap %.2e (floor)", result.absolute_gap);
  } else {
    std::snprintf(text, sizeof text, "relative gap %.2e", result.relative_gap);
  }
  return text;
}

nlohmann::json matrixJson(const Eigen::Matrix4d& matrix) {
  nlohmann::json rows = nlohmann::json::array();
  for (int i = 0; i < 4; ++i) {
    rows.push_back({matrix(i, 0), matrix(i, 1), matrix(i, 2), matrix(i, 3)});
  }
  return rows;
}

}  // namespace certreg::app
