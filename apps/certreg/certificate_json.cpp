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

namespace {

// The length of the valid UTF-8 sequence of a printable character at text[i], or 0.
std::size_t printableSequence(const std::string& text, std::size_t i) {
  const auto byte = [&](std::size_t k) { return static_cast<unsigned char>(text[k]); };
  const unsigned char lead = byte(i);
  if (lead >= 0x20 && lead < 0x7f) return 1;
  std::size_t length = 0;
  unsigned int code = 0;
  if (lead >= 0xc2 && lead <= 0xdf) {
    length = 2;
    code = lead & 0x1fu;
  } else if (lead >= 0xe0 && lead <= 0xef) {
    length = 3;
    code = lead & 0x0fu;
  } else if (lead >= 0xf0 && lead <= 0xf4) {
    length = 4;
    code = lead & 0x07u;
  } else {
    return 0;
  }
  if (i + length > text.size()) return 0;
  for (std::size_t k = 1; k < length; ++k) {
    if ((byte(i + k) & 0xc0u) != 0x80u) return 0;
    code = (code << 6) | (byte(i + k) & 0x3fu);
  }
  // Overlong forms, surrogates, beyond U+10FFFF and the C1 controls are not printable UTF-8.
  const unsigned int smallest[] = {0, 0, 0x80, 0x800, 0x10000};
  if (code < smallest[length] || (code >= 0xd800 && code <= 0xdfff) || code > 0x10ffff ||
      (code >= 0x80 && code < 0xa0)) {
    return 0;
  }
  return length;
}

}  // namespace

std::string printable(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (std::size_t i = 0; i < text.size();) {
    const std::size_t length = printableSequence(text, i);
    if (length > 0) {
      out.append(text, i, length);
      i += length;
    } else {
      char escaped[5];
      std::snprintf(escaped, sizeof escaped, "\\x%02x", static_cast<unsigned char>(text[i]));
      out += escaped;
      ++i;
    }
  }
  return out;
}

std::string jsonLine(const nlohmann::json& value) {
  return value.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

nlohmann::json matrixJson(const Eigen::Matrix4d& matrix) {
  nlohmann::json rows = nlohmann::json::array();
  for (int i = 0; i < 4; ++i) {
    rows.push_back({matrix(i, 0), matrix(i, 1), matrix(i, 2), matrix(i, 3)});
  }
  return rows;
}

}  // namespace certreg::app
