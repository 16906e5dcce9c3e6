#pragma once

// Floating-point rounding constants for the certificate's error bounds (docs/certificate.md), in
// the notation of Higham, "Accuracy and Stability of Numerical Algorithms" (2nd ed., sec. 3.1).

#include <cmath>
#include <cstdint>
#include <limits>

namespace certreg::rounding {

/// The unit roundoff u of a type: half its machine epsilon (IEEE arithmetic, round to nearest).
template <typename Scalar>
constexpr long double unitRoundoff() {
  return static_cast<long double>(std::numeric_limits<Scalar>::epsilon()) / 2.0L;
}

/// gamma_n = n u / (1 - n u): a product of n factors (1 + d_i), |d_i| <= u, lies within
/// 1 +- gamma_n (Higham, Lemma 3.1); infinite where n u >= 1.
template <typename Scalar>
constexpr long double gamma(long double n) {
  const long double nu = n * unitRoundoff<Scalar>();
  return nu < 1.0L ? nu / (1.0L - nu) : std::numeric_limits<long double>::infinity();
}

/// A non-negative bound computed in long double in a few dozen operations, enlarged to cover
/// the rounding of its own computation.
inline long double roundedUp(long double bound) {
  return bound * (1.0L + 64.0L * unitRoundoff<long double>());
}

/// `value` rounded to a double toward minus infinity.
inline long double lowerToDouble(long double value) {
  double rounded = static_cast<double>(value);
  if (static_cast<long double>(rounded) > value) {
    rounded = std::nextafter(rounded, -std::numeric_limits<double>::infinity());
  }
  return rounded;
}

/// `value` rounded to a double toward plus infinity.
inline double upperToDouble(long double value) {
  double rounded = static_cast<double>(value);
  if (static_cast<long double>(rounded) < value) {
    rounded = std::nextafter(rounded, std::numeric_limits<double>::infinity());
  }
  return rounded;
}

/// Roundings a term's contribution to M carries, relative to its magnitudes h_j h_k (centring,
/// the normal's normalisation, the products, a dot product; counted in docs/certificate.md).
constexpr int kTermRoundings = 24;

/// The entries of I - d d^T computed as e1 e1^T + e2 e2^T (e1 = d.unitOrthogonal(),
/// e2 = d x e1, d normalised in double) are within gamma_kLineBasisRoundings of the exact
/// projector of the given direction (docs/certificate.md).
constexpr int kLineBasisRoundings = 64;
/// The line metric's error a term (gamma_kLineBasisRoundings), relative to its magnitudes.
constexpr double kLineBasisError = static_cast<double>(gamma<double>(kLineBasisRoundings));

}  // namespace certreg::rounding
