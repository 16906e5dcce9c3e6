#include "certreg/tools/verify.hpp"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <limits>

#include "certreg/quadratic_form.hpp"

namespace certreg {

CertificateCheck checkCertificate(const std::vector<Correspondence>& correspondences,
                                  const RegistrationResult& result,
                                  const RegistrationSettings& settings) {
  using Vector3l = Eigen::Matrix<long double, 3, 1>;
  CertificateCheck check;
  const Eigen::Matrix3d& R = result.R_target_source;
  check.pose_valid = R.allFinite() && result.t_target_source.allFinite() &&
                     (R.transpose() * R - Eigen::Matrix3d::Identity()).norm() < 1e-9 &&
                     R.determinant() > 0.0;
  // Distances from the raw data in long double, directions normalised in long double (a metric
  // matrix rounded to double is indefinite by eps, which a long residual along a line turns
  // into a visibly negative cost).
  long double magnitude = 0.0L;
  for (const Correspondence& c : correspondences) {
    const Vector3l e = R.cast<long double>() * c.source_point.cast<long double>() +
                       result.t_target_source.cast<long double>() -
                       c.target_point.cast<long double>();
    const Vector3l d = c.target_direction.cast<long double>();
    long double distance = 0.0L;
    if (c.information) {
      distance = e.dot(c.information->cast<long double>() * e);
    } else if (c.type == PrimitiveType::kPoint) {
      distance = e.squaredNorm();
    } else if (c.type == PrimitiveType::kLine) {
      distance = e.squaredNorm() - std::pow(d.dot(e), 2) / d.squaredNorm();
    } else {
      distance = std::pow(d.dot(e), 2) / d.squaredNorm();
    }
    const long double weight = c.weight;
    check.direct_cost += weight * std::max(distance, 0.0L);
    const long double scale = c.information ? c.information->norm() : 1.0L;
    magnitude += weight * scale *
                 (c.source_point.cast<long double>().squaredNorm() +
                  c.target_point.cast<long double>().squaredNorm());
  }
  const QuadraticForm form = buildQuadraticForm(correspondences);
  const MarginalForm marginal = marginalizeTranslation(form, settings.translation_tolerance);
  const long double eps = std::numeric_limits<double>::epsilon();
  // The reported cost and bound are proved for the exact problem (docs/certificate.md), so
  // beyond the certificate's gap only the rounding of this check and of the data remain.
  check.tolerance = settings.certify_relative_gap * check.direct_cost +
                    settings.certify_absolute_gap * marginal.Q.norm() +
                    64.0L * eps * std::sqrt(magnitude * check.direct_cost) +
                    64.0L * eps * eps * magnitude;
  check.bound_holds = check.pose_valid && std::isfinite(static_cast<double>(check.direct_cost)) &&
                      check.direct_cost - result.lower_bound <= check.tolerance;
  return check;
}

}  // namespace certreg
