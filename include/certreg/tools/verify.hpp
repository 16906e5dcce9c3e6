#pragma once

#include <vector>

#include "certreg/correspondence.hpp"
#include "certreg/registration.hpp"

namespace certreg {

/// An a-posteriori check of a result, independent of the quadratic form: the cost of the
/// returned pose recomputed from the raw correspondences in long double.
struct CertificateCheck {
  long double direct_cost = 0.0L;  ///< sum of the weighted squared distances of (R, t)
  long double tolerance = 0.0L;    ///< how far direct_cost may exceed the lower bound
  /// direct_cost - lower_bound <= tolerance: the bound proves the pose optimal to the stated
  /// gap (certify_relative_gap, certify_absolute_gap * ||Q||_F), allowing for the rounding of
  /// the quadratic form (MarginalForm::rounding, and the same for M at the pose's translation)
  /// and of the data to double (64 eps sqrt(sum w ||C|| (|x|^2 + |y|^2) * cost)).
  bool bound_holds = false;
  bool pose_valid = false;  ///< R orthonormal with det +1 (to 1e-9), R and t finite
};

/// Checks `result` against `correspondences` (which must be valid) under `settings`.
CertificateCheck checkCertificate(const std::vector<Correspondence>& correspondences,
                                  const RegistrationResult& result,
                                  const RegistrationSettings& settings = {});

}  // namespace certreg
