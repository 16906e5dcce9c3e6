#include "pruning.hpp"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <mutex>

#include "maximum_clique.h"

namespace certreg {

bool isPlainPoint(const Correspondence& c) {
  return c.type == PrimitiveType::kPoint && !c.information && c.weight > 0.0;
}

std::vector<std::size_t> consistentPoints(const std::vector<Correspondence>& correspondences,
                                          const std::vector<double>& c2, std::size_t at_least) {
  std::vector<std::size_t> points;  // graph vertex -> correspondence
  std::vector<double> slack;        // c_i / sqrt(w_i): the bound on ||R x_i + t - y_i||
  for (std::size_t i = 0; i < correspondences.size(); ++i) {
    const Correspondence& c = correspondences[i];
    if (!isPlainPoint(c)) continue;
    points.push_back(i);
    slack.push_back(std::sqrt(c2[i] / c.weight));
  }
  if (points.size() < 3 || at_least > points.size()) return {};
  const auto n = static_cast<int>(points.size());
  std::vector<int> edges;
  for (int a = 0; a < n; ++a) {
    const Correspondence& p = correspondences[points[a]];
    for (int b = a + 1; b < n; ++b) {
      const Correspondence& q = correspondences[points[b]];
      const double source = (p.source_point - q.source_point).norm();
      const double target = (p.target_point - q.target_point).norm();
      if (std::abs(source - target) <= slack[a] + slack[b]) {
        edges.push_back(a);
        edges.push_back(b);
      }
    }
  }
  std::vector<int> members(points.size());
  int size = 0;
  {
    static std::mutex cliquer;  // Cliquer's search state is static (maximum_clique.h)
    const std::lock_guard<std::mutex> lock(cliquer);
    size = certreg_maximum_clique(n, edges.data(), static_cast<long>(edges.size() / 2),
                                  static_cast<int>(at_least), members.data());
  }
  std::vector<std::size_t> clique;
  clique.reserve(static_cast<std::size_t>(std::max(size, 0)));
  for (int k = 0; k < size; ++k) clique.push_back(points[members[k]]);
  return clique;
}

}  // namespace certreg
