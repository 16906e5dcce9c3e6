// Fuzz target: the solve API fed arbitrary correspondences (any doubles, any counts, any mix of
// points, lines, planes, weights and information matrices). Properties: no crash, hang or
// undefined behaviour; a status for everything; a valid rigid pose unless the input was
// rejected; and never `certified` when the cost recomputed independently from the returned
// (R, t) exceeds the certificate's lower bound by more than the stated tolerance.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "certreg/registration.hpp"
#include "certreg/tools/verify.hpp"

namespace {

void check(bool condition) {
  if (!condition) std::abort();
}

// Reads the input as a little program: a mode byte, then per correspondence a type byte and
// its numbers, each either a raw double (mode 0) or a 16-bit integer scaled by 2^(e - 8) with a
// per-input exponent e (mode 1: well-formed, varied magnitudes).
class Reader {
 public:
  Reader(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}
  bool empty() const { return position_ >= size_; }
  std::uint8_t byte() { return position_ < size_ ? data_[position_++] : 0; }
  double number(int mode, double scale) {
    if (mode == 0) {
      double value = 0.0;
      std::uint8_t bytes[8] = {};
      for (std::uint8_t& b : bytes) b = byte();
      std::memcpy(&value, bytes, sizeof value);
      return value;
    }
    const auto high = static_cast<std::uint16_t>(byte() << 8);
    const auto raw = static_cast<std::int16_t>(high | byte());
    return scale * static_cast<double>(raw) / 256.0;
  }

 private:
  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t position_ = 0;
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Reader reader(data, size);
  const std::uint8_t header = reader.byte();
  const int mode = header & 1;
  const bool olsson = (header & 2) != 0;
  const double scale = std::ldexp(1.0, static_cast<int>(reader.byte() % 48) - 24);
  std::vector<certreg::Correspondence> correspondences;
  while (!reader.empty() && correspondences.size() < 200) {
    const std::uint8_t kind = reader.byte();
    auto vector3 = [&] {
      const double x = reader.number(mode, scale);
      const double y = reader.number(mode, scale);
      return Eigen::Vector3d(x, y, reader.number(mode, scale));
    };
    const Eigen::Vector3d x = vector3();
    const Eigen::Vector3d y = vector3();
    certreg::Correspondence c;
    switch (kind % 4) {
      case 0:
        c = certreg::Correspondence::pointToPoint(x, y);
        break;
      case 1:
        c = certreg::Correspondence::pointToLine(x, y, vector3());
        break;
      case 2:
        c = certreg::Correspondence::pointToPlane(x, y, vector3());
        break;
      default: {
        Eigen::Matrix3d root;
        for (int k = 0; k < 9; ++k) root(k / 3, k % 3) = reader.number(mode, 1.0);
        c = certreg::Correspondence::withInformation(x, y, root.transpose() * root);
      }
    }
    if (kind & 4) c.weight = std::ldexp(std::abs(reader.number(mode, 1.0)) + 1e-3, kind >> 4);
    correspondences.push_back(c);
  }

  certreg::RegistrationSettings settings;
  if (olsson) settings.relaxation = certreg::RelaxationType::kOlsson;
  const certreg::RegistrationResult result = certreg::solve(correspondences, settings);
  check(std::string(certreg::toString(result.status)) != "unknown");
  if (result.status == certreg::RegistrationStatus::kInvalidInput) return 0;
  const certreg::CertificateCheck verdict =
      certreg::checkCertificate(correspondences, result, settings);
  check(verdict.pose_valid);
  if (result.certified()) check(verdict.bound_holds);
  return 0;
}
