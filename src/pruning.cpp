#include "pruning.hpp"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <mutex>

#ifdef CERTREG_HAVE_CLIQUER
#include "maximum_clique.h"
#endif

namespace certreg {

bool isPlainPoint(const Correspondence& c) {
  return c.type == PrimitiveType::kPoint && !c.information && c.weight > 0.0;
}

bool haveCliqueSearch() {
#ifdef CERTREG_HAVE_CLIQUER
  return true;
#else
  return false;
#endif
}

std::vector<std::size_t> consistentPoints(const std::vector<Correspondence>& correspondences,
                                          const std::vector<double>& c2) {
  if (!haveCliqueSearch()) return {};
  std::vector<std::size_t> points;  // graph vertex -> correspondence
  for (std::size_t i = 0; i < correspondences.size(); ++i) {
    if (isPlainPoint(correspondences[i])) points.push_back(i);
  }
  if (points.size() < 3) return {};
  const auto n = static_cast<Eigen::Index>(points.size());
  // Structure of arrays, for a pair loop the compiler vectorises.
  Eigen::Matrix3Xd x(3, n), y(3, n);
  Eigen::VectorXd slack(n);  // c_i / sqrt(w_i): the bound on ||R x_i + t - y_i||
  for (Eigen::Index a = 0; a < n; ++a) {
    const Correspondence& c = correspondences[points[static_cast<std::size_t>(a)]];
    x.col(a) = c.source_point;
    y.col(a) = c.target_point;
    slack(a) = std::sqrt(c2[points[static_cast<std::size_t>(a)]] / c.weight);
  }
  const Eigen::Index words = (n + 63) / 64;
  std::vector<std::uint64_t> rows(static_cast<std::size_t>(n * words), 0);
  Eigen::VectorXd excess(n);  // | ||x_a - x_b|| - ||y_a - y_b|| | - slack_b, for b > a
  for (Eigen::Index a = 0; a + 1 < n; ++a) {
    const Eigen::Index rest = n - a - 1;
    excess.tail(rest) = ((x.rightCols(rest).colwise() - x.col(a)).colwise().norm() -
                         (y.rightCols(rest).colwise() - y.col(a)).colwise().norm())
                            .transpose()
                            .cwiseAbs() -
                        slack.tail(rest);
    for (Eigen::Index b = a + 1; b < n; ++b) {
      if (!(excess(b) <= slack(a))) continue;
      rows[static_cast<std::size_t>(a * words + b / 64)] |= std::uint64_t{1} << (b % 64);
      rows[static_cast<std::size_t>(b * words + a / 64)] |= std::uint64_t{1} << (a % 64);
    }
  }
  std::vector<int> members(points.size());
  int size = 0;
#ifdef CERTREG_HAVE_CLIQUER
  {
    static std::mutex cliquer;  // Cliquer's search state is static (maximum_clique.h)
    const std::lock_guard<std::mutex> lock(cliquer);
    size = certreg_maximum_clique(static_cast<int>(n), rows.data(), static_cast<int>(words),
                                  members.data());
  }
#endif
  std::vector<std::size_t> clique;
  clique.reserve(static_cast<std::size_t>(std::max(size, 0)));
  for (int k = 0; k < size; ++k) clique.push_back(points[static_cast<std::size_t>(members[k])]);
  return clique;
}

}  // namespace certreg
