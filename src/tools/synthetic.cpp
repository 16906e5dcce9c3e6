#include "certreg/tools/synthetic.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <numeric>

namespace certreg {

namespace {

Eigen::Vector3d randomUnitVector(std::mt19937_64& rng) {
  std::normal_distribution<double> normal;
  Eigen::Vector3d v;
  do {
    v = Eigen::Vector3d(normal(rng), normal(rng), normal(rng));
  } while (v.norm() < 1e-9);
  return v.normalized();
}

Eigen::Vector3d randomPointInBall(double radius, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  Eigen::Vector3d v;
  do {
    v = Eigen::Vector3d(uniform(rng), uniform(rng), uniform(rng));
  } while (v.squaredNorm() > 1.0);
  return radius * v;
}

}  // namespace

PrimitiveMix randomMix(int m_hat, std::mt19937_64& rng) {
  PrimitiveMix mix;
  int remaining = m_hat;
  while (remaining > 0) {
    const int largest = std::min(remaining, 3);  // 3: point, 2: line, 1: plane
    const int cost = std::uniform_int_distribution<int>(1, largest)(rng);
    if (cost == 3) ++mix.points;
    if (cost == 2) ++mix.lines;
    if (cost == 1) ++mix.planes;
    remaining -= cost;
  }
  return mix;
}

Eigen::Matrix3d randomRotation(std::mt19937_64& rng) {
  std::normal_distribution<double> normal;
  Eigen::Quaterniond q(normal(rng), normal(rng), normal(rng), normal(rng));
  q.normalize();
  return q.toRotationMatrix();
}

SyntheticProblem generateProblem(const SyntheticSettings& settings, std::mt19937_64& rng) {
  SyntheticProblem problem;
  problem.R_target_source = randomRotation(rng);
  std::uniform_real_distribution<double> uniform(-settings.translation_range,
                                                 settings.translation_range);
  problem.t_target_source = Eigen::Vector3d(uniform(rng), uniform(rng), uniform(rng));
  std::normal_distribution<double> noise(0.0, 1.0);
  auto measured = [&](const Eigen::Vector3d& on_primitive) {
    const Eigen::Vector3d noisy =
        on_primitive + settings.sigma * Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    return Eigen::Vector3d(problem.R_target_source.transpose() * (noisy - problem.t_target_source));
  };
  std::uniform_real_distribution<double> offset(-settings.radius, settings.radius);
  for (int i = 0; i < settings.mix.points; ++i) {
    const Eigen::Vector3d y = randomPointInBall(settings.radius, rng);
    problem.correspondences.push_back(Correspondence::pointToPoint(measured(y), y));
  }
  for (int i = 0; i < settings.mix.lines; ++i) {
    const Eigen::Vector3d y = randomPointInBall(settings.radius, rng);
    const Eigen::Vector3d d = randomUnitVector(rng);
    problem.correspondences.push_back(
        Correspondence::pointToLine(measured(y + offset(rng) * d), y, d));
  }
  for (int i = 0; i < settings.mix.planes; ++i) {
    const Eigen::Vector3d y = randomPointInBall(settings.radius, rng);
    const Eigen::Vector3d n = randomUnitVector(rng);
    const Eigen::Vector3d u = n.unitOrthogonal();
    const Eigen::Vector3d v = n.cross(u);
    problem.correspondences.push_back(
        Correspondence::pointToPlane(measured(y + offset(rng) * u + offset(rng) * v), y, n));
  }
  const auto count = problem.correspondences.size();
  const auto outliers = static_cast<std::size_t>(
      std::llround(settings.outlier_fraction * static_cast<double>(count)));
  if (outliers > 0) {  // no draws otherwise: the problems of a seed stay as they are
    std::vector<std::size_t> order(count);
    std::iota(order.begin(), order.end(), std::size_t{0});
    std::shuffle(order.begin(), order.end(), rng);
    problem.outliers.assign(order.begin(), order.begin() + static_cast<std::ptrdiff_t>(outliers));
    std::sort(problem.outliers.begin(), problem.outliers.end());
    for (const std::size_t i : problem.outliers) {
      problem.correspondences[i].target_point =
          Eigen::Vector3d(offset(rng), offset(rng), offset(rng));
    }
  }
  return problem;
}

}  // namespace certreg
