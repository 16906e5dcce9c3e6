#include "soak.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <ostream>
#include <random>
#include <thread>

#include "certreg/so3.hpp"
#include "certreg/tools/synthetic.hpp"
#include "certreg/tools/verify.hpp"
#include "oracle.hpp"

namespace certreg::soak {

namespace {

double logUniform(std::mt19937_64& rng, double low_exponent, double high_exponent) {
  return std::pow(10.0, std::uniform_real_distribution<double>(low_exponent, high_exponent)(rng));
}

Eigen::Vector3d unitVector(std::mt19937_64& rng) {
  std::normal_distribution<double> normal;
  return Eigen::Vector3d(normal(rng), normal(rng), normal(rng)).normalized();
}

double noiseLevel(std::mt19937_64& rng) {
  return std::uniform_real_distribution<double>()(rng) < 0.1 ? 0.0 : logUniform(rng, -3.0, 3.0);
}

// Measured points of given primitives seen from a random pose: x = R^T (y + noise - t).
struct Measurer {
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  double sigma;
  std::mt19937_64& rng;
  Eigen::Vector3d operator()(const Eigen::Vector3d& on_primitive) {
    std::normal_distribution<double> noise(0.0, sigma);
    const Eigen::Vector3d noisy =
        on_primitive + Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    return R.transpose() * (noisy - t);
  }
};

std::vector<Correspondence> nearParallelPlanes(std::mt19937_64& rng) {
  Measurer measure{randomRotation(rng), 10.0 * unitVector(rng), noiseLevel(rng), rng};
  const Eigen::Vector3d axis = unitVector(rng);
  const double spread = logUniform(rng, -4.0, -1.0);
  std::uniform_real_distribution<double> uniform(-10.0, 10.0);
  std::vector<Correspondence> out;
  const int planes = std::uniform_int_distribution<int>(4, 8)(rng);
  for (int i = 0; i < planes; ++i) {
    const Eigen::Vector3d n = (axis + spread * unitVector(rng)).normalized();
    const Eigen::Vector3d y(uniform(rng), uniform(rng), uniform(rng));
    const Eigen::Vector3d u = n.unitOrthogonal();
    const Eigen::Vector3d on_plane = y + uniform(rng) * u + uniform(rng) * n.cross(u);
    out.push_back(Correspondence::pointToPlane(measure(on_plane), y, n));
  }
  // A point or a line so that m_hat reaches 7 or more, otherwise the translation along the
  // planes is unobservable by construction.
  const Eigen::Vector3d y(uniform(rng), uniform(rng), uniform(rng));
  out.push_back(Correspondence::pointToPoint(measure(y), y));
  return out;
}

std::vector<Correspondence> nearCollinearPoints(std::mt19937_64& rng) {
  Measurer measure{randomRotation(rng), 10.0 * unitVector(rng), noiseLevel(rng), rng};
  const Eigen::Vector3d direction = unitVector(rng);
  const double spread = logUniform(rng, -4.0, -1.0);
  std::uniform_real_distribution<double> uniform(-10.0, 10.0);
  std::vector<Correspondence> out;
  const int points = std::uniform_int_distribution<int>(3, 6)(rng);
  for (int i = 0; i < points; ++i) {
    const Eigen::Vector3d y = uniform(rng) * direction + spread * unitVector(rng);
    out.push_back(Correspondence::pointToPoint(measure(y), y));
  }
  if (std::uniform_int_distribution<int>(0, 1)(rng) == 1) {
    const Eigen::Vector3d n = unitVector(rng);
    const Eigen::Vector3d y(uniform(rng), uniform(rng), uniform(rng));
    out.push_back(
        Correspondence::pointToPlane(measure(y + uniform(rng) * n.unitOrthogonal()), y, n));
  }
  return out;
}

}  // namespace

const char* toString(Corner corner) {
  switch (corner) {
    case Corner::kMinimal:
      return "minimal";
    case Corner::kFarFromOrigin:
      return "far_from_origin";
    case Corner::kScaled:
      return "scaled";
    case Corner::kExtremeWeights:
      return "extreme_weights";
    case Corner::kNearParallelPlanes:
      return "near_parallel_planes";
    case Corner::kNearCollinearPoints:
      return "near_collinear_points";
    case Corner::kDuplicated:
      return "duplicated";
  }
  return "unknown";
}

Problem makeProblem(std::uint64_t seed, std::uint64_t index) {
  std::seed_seq sequence{static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32),
                         static_cast<std::uint32_t>(index),
                         static_cast<std::uint32_t>(index >> 32)};
  std::mt19937_64 rng(sequence);
  Problem problem;
  problem.corner = static_cast<Corner>(index % kCornerCount);
  if (problem.corner == Corner::kNearParallelPlanes) {
    problem.correspondences = nearParallelPlanes(rng);
    return problem;
  }
  if (problem.corner == Corner::kNearCollinearPoints) {
    problem.correspondences = nearCollinearPoints(rng);
    return problem;
  }
  SyntheticSettings settings;
  const int m_hat =
      problem.corner == Corner::kMinimal ? 7 : std::uniform_int_distribution<int>(7, 15)(rng);
  settings.mix = randomMix(m_hat, rng);
  settings.sigma = noiseLevel(rng);
  std::vector<Correspondence>& c = problem.correspondences;
  c = generateProblem(settings, rng).correspondences;
  switch (problem.corner) {
    case Corner::kFarFromOrigin: {
      const Eigen::Vector3d source_shift = logUniform(rng, 3.0, 6.0) * unitVector(rng);
      const Eigen::Vector3d target_shift = logUniform(rng, 3.0, 6.0) * unitVector(rng);
      for (Correspondence& k : c) {
        k.source_point += source_shift;
        k.target_point += target_shift;
      }
      break;
    }
    case Corner::kScaled: {
      const double scale = logUniform(rng, -3.0, 3.0);
      for (Correspondence& k : c) {
        k.source_point *= scale;
        k.target_point *= scale;
      }
      break;
    }
    case Corner::kExtremeWeights:
      for (Correspondence& k : c) k.weight = logUniform(rng, -6.0, 6.0);
      break;
    case Corner::kDuplicated: {
      const std::size_t original = c.size();
      for (std::size_t i = 0; i < original; ++i) {
        const int copies = std::uniform_int_distribution<int>(0, 4)(rng);
        for (int k = 0; k < copies; ++k) c.push_back(c[i]);
      }
      break;
    }
    default:
      break;
  }
  return problem;
}

Outcome checkProblem(const Problem& problem, Registration& registration, int oracle_starts,
                     std::uint64_t oracle_seed) {
  Outcome outcome;
  outcome.corner = problem.corner;
  const RegistrationResult result = registration.solve(problem.correspondences);
  outcome.status = result.status;
  outcome.relative_gap = result.relative_gap;
  outcome.certified_by = result.certified_by;
  if (result.status == RegistrationStatus::kInvalidInput) return outcome;
  const CertificateCheck check =
      checkCertificate(problem.correspondences, result, registration.settings());
  if (!check.pose_valid) {
    outcome.invalid_pose = true;
    outcome.detail = "the returned pose is not a valid rigid transform";
    return outcome;
  }
  if (!result.certified()) return outcome;
  if (!check.bound_holds) {
    outcome.false_certificate = true;
    char detail[200];
    std::snprintf(detail, sizeof detail,
                  "recomputed cost %.17g exceeds the lower bound %.17g by more than %.3g",
                  static_cast<double>(check.direct_cost), result.lower_bound,
                  static_cast<double>(check.tolerance));
    outcome.detail = detail;
    return outcome;
  }
  std::mt19937_64 rng(oracle_seed);
  const std::vector<oracle::LocalMinimum> minima =
      oracle::multiStartLocalSearch(problem.correspondences, oracle_starts, rng);
  if (!minima.empty() &&
      minima.front().cost < static_cast<double>(check.direct_cost - check.tolerance) -
                                1e-9 * static_cast<double>(check.direct_cost)) {
    outcome.false_certificate = true;
    char detail[200];
    std::snprintf(detail, sizeof detail,
                  "a local search found cost %.17g below the certified %.17g", minima.front().cost,
                  result.cost);
    outcome.detail = detail;
  }
  return outcome;
}

void Report::add(const Outcome& outcome) {
  ++problems;
  const auto status = static_cast<std::size_t>(outcome.status);
  ++by_status[status];
  ++by_corner[static_cast<std::size_t>(outcome.corner)][status];
  if (outcome.status == RegistrationStatus::kCertified) {
    if (outcome.certified_by == CertifiedBy::kRelativeGap) {
      worst_certified_gap = std::max(worst_certified_gap, outcome.relative_gap);
    } else {
      ++certified_by_absolute_gap;
    }
  }
  if (outcome.false_certificate) ++false_certificates;
  if (outcome.invalid_pose) ++invalid_poses;
  if ((outcome.false_certificate || outcome.invalid_pose) && failures.size() < 20) {
    failures.push_back("problem " + std::to_string(outcome.index) + " (" +
                       toString(outcome.corner) + "): " + outcome.detail);
  }
}

void Report::print(std::ostream& out) const {
  const RegistrationStatus statuses[] = {
      RegistrationStatus::kCertified, RegistrationStatus::kNotCertified,
      RegistrationStatus::kDegenerate, RegistrationStatus::kInvalidInput,
      RegistrationStatus::kSolverFailed};
  out << "problems " << problems;
  for (const RegistrationStatus status : statuses) {
    out << ", " << certreg::toString(status) << ' ' << by_status[static_cast<std::size_t>(status)];
  }
  out << "\nfalse certificates " << false_certificates << ", invalid poses " << invalid_poses
      << ", worst relative gap among the certified " << worst_certified_gap
      << " (certified by the absolute floor: " << certified_by_absolute_gap << ")\n";
  for (int corner = 0; corner < kCornerCount; ++corner) {
    out << "  " << toString(static_cast<Corner>(corner)) << ":";
    for (const RegistrationStatus status : statuses) {
      out << ' ' << certreg::toString(status) << ' '
          << by_corner[static_cast<std::size_t>(corner)][static_cast<std::size_t>(status)];
    }
    out << "\n";
  }
  for (const std::string& failure : failures) out << "  FAILURE " << failure << "\n";
}

Report run(std::uint64_t seed, std::uint64_t count, int threads, int oracle_starts, bool progress) {
  Report report;
  std::mutex mutex;
  std::atomic<std::uint64_t> next{0};
  std::atomic<std::uint64_t> done{0};
  std::vector<std::thread> workers;
  for (int worker = 0; worker < std::max(1, threads); ++worker) {
    workers.emplace_back([&] {
      Registration registration;
      for (std::uint64_t index = next++; index < count; index = next++) {
        Outcome outcome =
            checkProblem(makeProblem(seed, index), registration, oracle_starts, seed ^ index);
        outcome.index = index;
        {
          std::lock_guard<std::mutex> lock(mutex);
          report.add(outcome);
        }
        const std::uint64_t finished = ++done;
        if (progress && finished % 1000 == 0) {
          std::fprintf(stderr, "\r%llu/%llu", static_cast<unsigned long long>(finished),
                       static_cast<unsigned long long>(count));
        }
      }
    });
  }
  for (std::thread& worker : workers) worker.join();
  if (progress) std::fprintf(stderr, "\n");
  return report;
}

}  // namespace certreg::soak
