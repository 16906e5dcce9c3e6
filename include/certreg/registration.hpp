#pragma once

#include <Eigen/Core>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "certreg/correspondence.hpp"
#include "certreg/quadratic_form.hpp"
#include "certreg/relaxation.hpp"
#include "certreg/sdp_solver.hpp"

namespace certreg {

enum class RegistrationStatus {
  kCertified,     // the lower bound proves the pose globally optimal (to the stated gap)
  kNotCertified,  // a valid pose, the best found, with a lower bound that does not close the gap
  kDegenerate,    // the translation is not observable or the optimal rotation is not unique
  kInvalidInput,  // the input was rejected; see reason
  kSolverFailed,  // the SDP solver failed; the pose is the best local one
};

const char* toString(RegistrationStatus status);

/// Which test closed the gap between the proved cost and the proved lower bound.
enum class CertifiedBy {
  kNone,           ///< not certified
  kRelativeGap,    ///< absolute_gap <= certify_relative_gap * U
  kAbsoluteFloor,  ///< absolute_gap <= certify_absolute_gap * ||Q||_F
};

/// "relative", "absolute_floor", or "none".
const char* toString(CertifiedBy certified_by);

/// The SDP settings a certificate needs: the certificate's gap of 1e-9, and the rank-one polish
/// on to 1e-13 (SdpSettings::polish_tolerance): at a cost about zero the certificate's absolute
/// floor needs lambda_min(Z) within about 1e-12 ||Q|| of zero, which a dual accurate to 1e-9 may
/// miss (noise-free problems, m_hat 10, Olsson relaxation: 66 of 100 certified without it, 99
/// with it, 98 without the polish).
inline SdpSettings certificateSdpSettings() {
  SdpSettings settings = SdpSettings::withTolerance(1e-9);
  settings.polish_tolerance = 1e-13;
  return settings;
}

struct RegistrationSettings {
  RelaxationType relaxation = RelaxationType::kStrengthened;
  SdpSettings sdp = certificateSdpSettings();
  /// With the strengthened relaxation, the SDP is first solved to this relative gap and
  /// infeasibility (when looser than sdp's) from the relaxation's start (buildRelaxation);
  /// only when that result is not certified, again to it from the solver's default start, then
  /// to sdp's. Polishing the multipliers closes the gap from 1e-4 about always (400 random
  /// problems, sigma 0.1 to 1000: none of the 395 not degenerate needed a later pass). That
  /// first pass stops its polish at its tolerance; the later ones polish on to sdp's
  /// polish_tolerance. The Olsson relaxation, seldom tight, is solved once, with sdp's settings
  /// from that start.
  double sdp_first_tolerance = 1e-4;
  /// Certified when absolute_gap <= certify_relative_gap * U (U the proved upper bound on the
  /// pose's cost, docs/certificate.md) ...
  double certify_relative_gap = 1e-9;
  /// ... or when absolute_gap <= certify_absolute_gap * ||Q||_F: the floor that decides where
  /// the cost is small against ||Q||, above the proof's resolution (docs/certificate.md).
  double certify_absolute_gap = 1e-10;
  /// The rotation is not unique when lambda_2(Z) <= degeneracy_tolerance * ||Q||_F.
  double degeneracy_tolerance = 1e-7;
  /// The translation is not observable when lambda_min(M_tt) <= this * lambda_max(M_tt).
  double translation_tolerance = 1e-10;
  int refinement_iterations = 30;  ///< Newton steps on SO(3)
  /// When lambda_2(Z) is about zero or the bound does not certify, search 24 local minima for a
  /// distinct rotation: one of equal cost makes the result `degenerate`, a cheaper one (loose
  /// relaxation) becomes the pose. Off, the pose is the relaxation's own, refined locally (the
  /// paper's baseline behaviour).
  bool check_uniqueness = true;
};

/// Outcome of one registration. Costs, bounds and eigenvalues are in the caller's units.
struct RegistrationResult {
  static constexpr double kNotComputed = std::numeric_limits<double>::quiet_NaN();

  RegistrationStatus status = RegistrationStatus::kInvalidInput;
  RelaxationType relaxation = RelaxationType::kStrengthened;
  Eigen::Matrix3d R_target_source = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t_target_source = Eigen::Vector3d::Zero();
  /// NaN where not computed: all five for invalid input, the eigenvalues when no SDP was solved.
  double cost = kNotComputed;         ///< f(R, t), the summed weighted squared distances
  double lower_bound = kNotComputed;  ///< proved: f* >= lower_bound (docs/certificate.md)
  /// U - lower_bound, U a proved upper bound on the exact cost of (R, t) (at least cost, by the
  /// form's rounding at most): the certificate's gap.
  double absolute_gap = kNotComputed;
  double relative_gap = kNotComputed;       ///< absolute_gap / U; 0 when both vanish
  double min_eigenvalue = kNotComputed;     ///< of the dual matrix Z
  double second_eigenvalue = kNotComputed;  ///< of Z; about zero when the rotation is not unique
  int effective_count = 0;                  ///< m_hat, eq. 18
  int iterations = 0;                       ///< interior-point iterations (of every SDP pass)
  /// Of the last SDP solved; kOptimal when warm_started (no SDP solved).
  SdpStatus sdp_status = SdpStatus::kNumericalFailure;
  /// Certified from a previous result's multipliers (Registration::solve with a warm start),
  /// without solving an SDP.
  bool warm_started = false;
  /// The multipliers of the certificate's lower bound, (y, gamma) of the dual (D) in M's units
  /// (the constraints of relaxationConstraints(relaxation)); empty when no bound was computed
  /// (invalid input, or degenerate before the SDP). A warm start for a similar problem.
  Eigen::VectorXd multipliers;
  /// Which test certified the pose; kNone unless the status is kCertified.
  CertifiedBy certified_by = CertifiedBy::kNone;
  /// Wall time of the solve call that made this result: from the correspondences (their
  /// validation and accumulation included) or from the form, to the certificate.
  double solve_time_us = 0.0;
  std::optional<std::size_t> offending_index;  ///< the correspondence an input error is about
  std::string reason;                          ///< why the status is not certified, if known

  bool certified() const { return status == RegistrationStatus::kCertified; }
  /// 4x4 homogeneous T_target_source.
  Eigen::Matrix4d T_target_source() const;
  /// "correspondence K: reason" when an input error names a correspondence, else the reason.
  std::string message() const;
};

/// The whole pipeline of Alg. 1 and 2: quadratic form, marginalisation, relaxation, SDP,
/// recovery, local refinement, dual polishing and the certificate. Holds the SDP workspace, so
/// one instance reused over many problems does not allocate per solve. Not thread-safe: use one
/// instance per thread.
class Registration {
 public:
  explicit Registration(RegistrationSettings settings = {});

  /// Validates the correspondences, builds the form and solves.
  RegistrationResult solve(const std::vector<Correspondence>& correspondences);
  /// Solves from an already accumulated form of valid inputs; a form with m_hat < 7 or with
  /// overflowed entries is `invalid_input`.
  RegistrationResult solve(const QuadraticForm& form);

  /// Warm-started solves, for sequences of similar problems (ICP or GNC iterations): first the
  /// rotation of `previous` (a result of this instance's relaxation) is refined locally for the
  /// new form and previous.multipliers are polished for it (notes sec. 3); when the proved bound
  /// certifies that pose, with the second eigenvalue of Z clear of zero (the optimum unique), the
  /// result is returned with warm_started set and no SDP solved: the pose the cold solve would
  /// certify, with its own proof. Otherwise, or when previous has no multipliers, the cold solve.
  RegistrationResult solve(const QuadraticForm& form, const RegistrationResult& previous);
  RegistrationResult solve(const std::vector<Correspondence>& correspondences,
                           const RegistrationResult& previous);

  const RegistrationSettings& settings() const { return settings_; }

 private:
  // The form of valid correspondences, or the invalid_input result.
  std::optional<QuadraticForm> accumulate(const std::vector<Correspondence>& correspondences,
                                          RegistrationResult& invalid) const;
  // Whether the form can be solved; else the invalid_input result.
  bool acceptable(const QuadraticForm& form, RegistrationResult& invalid) const;
  // The warm start first when previous is given.
  RegistrationResult solveForm(const QuadraticForm& form, const RegistrationResult* previous);
  RegistrationResult solveCorrespondences(const std::vector<Correspondence>& correspondences,
                                          const RegistrationResult* previous);
  // The warm certificate from previous, when it certifies.
  std::optional<RegistrationResult> warmCertified(const QuadraticForm& form,
                                                  const MarginalForm& marginal, const Matrix10d& Q,
                                                  double scale,
                                                  const RegistrationResult& previous) const;
  // Recovery and certificate from one SDP solution (everything but the solve time).
  RegistrationResult certifySolution(const QuadraticForm& form, const MarginalForm& marginal,
                                     const Matrix10d& Q, double scale, const SdpProblem& problem,
                                     const SdpSolution& solution) const;
  // The proved cost, bound, gaps and certified_by of result's pose, from multipliers y of the
  // normalised Q = marginal.Q / scale.
  void certify(const QuadraticForm& form, const MarginalForm& marginal, const SdpProblem& problem,
               const Eigen::VectorXd& y, double scale, long double min_eigenvalue,
               RegistrationResult& result) const;

  RegistrationSettings settings_;
  SdpSolver sdp_solver_;
  SdpProblem constraints_;  // the relaxation's constraints A alone, for warm starts
};

/// One-shot convenience: Registration(settings).solve(correspondences).
RegistrationResult solve(const std::vector<Correspondence>& correspondences,
                         const RegistrationSettings& settings = {});

}  // namespace certreg
