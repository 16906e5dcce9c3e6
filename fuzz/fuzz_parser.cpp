// Fuzz target: the correspondence-file parser, its round trip through writeCorrespondences, and
// the solve of whatever it accepts. Properties: no crash or undefined behaviour; every input gets
// either correspondences (with their line numbers) or an error with a line; what is written back
// parses to the same correspondences; solving gives a status.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <sstream>
#include <string>

#include "certreg/registration.hpp"
#include "certreg/tools/correspondence_file.hpp"

namespace {

bool same(double a, double b) { return a == b || (std::isnan(a) && std::isnan(b)); }

bool sameVector(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return same(a.x(), b.x()) && same(a.y(), b.y()) && same(a.z(), b.z());
}

void check(bool condition) {
  if (!condition) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::istringstream input(std::string(reinterpret_cast<const char*>(data), size));
  const certreg::CorrespondenceFile file = certreg::parseCorrespondences(input);
  if (file.error_line) {
    check(!file.error.empty());
    check(*file.error_line >= 1);
    return 0;
  }
  check(file.correspondences.size() == file.line_numbers.size());
  std::ostringstream written;
  certreg::writeCorrespondences(written, file.correspondences);
  std::istringstream again(written.str());
  const certreg::CorrespondenceFile reread = certreg::parseCorrespondences(again);
  check(!reread.error_line);
  check(reread.correspondences.size() == file.correspondences.size());
  for (std::size_t i = 0; i < file.correspondences.size(); ++i) {
    const certreg::Correspondence& a = file.correspondences[i];
    const certreg::Correspondence& b = reread.correspondences[i];
    check(a.type == b.type);
    check(sameVector(a.source_point, b.source_point));
    check(sameVector(a.target_point, b.target_point));
    check(a.type == certreg::PrimitiveType::kPoint ||
          sameVector(a.target_direction, b.target_direction));
    check(same(a.weight, b.weight));
  }
  if (file.correspondences.size() <= 64) {
    const certreg::RegistrationResult result = certreg::solve(file.correspondences);
    check(std::string(certreg::toString(result.status)) != "unknown");
  }
  return 0;
}
