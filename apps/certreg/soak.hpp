#pragma once

#include <array>
#include <cstdint>
#include <iosfwd>
#include <string>
#include <vector>

#include "certreg/correspondence.hpp"
#include "certreg/registration.hpp"

namespace certreg::soak {

/// The hard corners the soak draws problems from, in turn.
enum class Corner {
  kMinimal,              // m_hat = 7, sigma log-uniform in [1e-3, 1e3] (or 0)
  kFarFromOrigin,        // both frames shifted by up to 1e6
  kScaled,               // coordinates scaled by 1e-3 to 1e3
  kExtremeWeights,       // weights log-uniform in [1e-6, 1e6]
  kNearParallelPlanes,   // plane normals within 1e-4 to 1e-1 rad of one direction
  kNearCollinearPoints,  // points within 1e-4 to 1e-1 of one line
  kDuplicated,           // some correspondences repeated up to 5 times
};
inline constexpr int kCornerCount = 7;
const char* toString(Corner corner);

struct Problem {
  Corner corner = Corner::kMinimal;
  std::vector<Correspondence> correspondences;
};

/// Problem `index` of the soak with this seed (deterministic; the corner is index % 7).
Problem makeProblem(std::uint64_t seed, std::uint64_t index);

/// One problem's verdict. A false certificate is a `certified` result whose pose's cost,
/// recomputed from the raw data, exceeds the lower bound by more than the stated tolerance, or
/// which a multi-start local search beats.
struct Outcome {
  std::uint64_t index = 0;
  Corner corner = Corner::kMinimal;
  RegistrationStatus status = RegistrationStatus::kInvalidInput;
  bool false_certificate = false;
  bool invalid_pose = false;  // a non-rejected result without a valid rigid pose
  double relative_gap = 0.0;
  CertifiedBy certified_by = CertifiedBy::kNone;
  std::string detail;  // what was wrong, for a false certificate or an invalid pose
};

Outcome checkProblem(const Problem& problem, Registration& registration, int oracle_starts,
                     std::uint64_t oracle_seed);

struct Report {
  std::size_t problems = 0;
  std::array<std::size_t, 5> by_status{};  // indexed by RegistrationStatus
  std::array<std::array<std::size_t, 5>, kCornerCount> by_corner{};
  std::size_t false_certificates = 0;
  std::size_t invalid_poses = 0;
  double worst_certified_gap = 0.0;           // over the certified by the relative gap
  std::size_t certified_by_absolute_gap = 0;  // certified by the absolute floor
  std::vector<std::string> failures;          // details of the first few failures

  void add(const Outcome& outcome);
  bool passed() const { return false_certificates == 0 && invalid_poses == 0; }
  void print(std::ostream& out) const;
};

/// Runs problems [0, count) on `threads` workers with `oracle_starts` local searches each.
Report run(std::uint64_t seed, std::uint64_t count, int threads, int oracle_starts, bool progress);

}  // namespace certreg::soak
