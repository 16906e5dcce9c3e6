#pragma once

// The quadratic form's sums over point-to-plane terms in AVX-512 or in AVX2 and FMA, for the CPUs
// that have them (haveAvx512, sdp_kernels::haveAvx2), chosen at run time like the SDP solver's
// kernels and on raw arrays for the same reason (the library is compiled for baseline x86-64).

#include <cstddef>

#include "sdp_kernels.hpp"

namespace certreg::accumulation_kernels {

// Sums laid out as QuadraticFormAccumulator's members (column-major): the 10 x 6 sum of
// w p(x) q(c)^T, p(x) the upper triangle of x~ x~^T (x~ = [x; 1]) and q(c) that of c c^T, in
// their order there; the 4 x 3 sum of w (c.y) x~ c^T; the sum of w (c.y)^2; the sum of
// w (|c0 y0| + |c1 y1| + |c2 y2|)^2, the magnitude that bounds the rounding of c.y.
// The kernels sum in double over blocks of kBlock columns and add each block's sums to the
// batch's by Knuth's two-sum, keeping the rounding errors of those additions apart: the sums are
// these plus their errors, and their rounding does not grow with the count.
struct PlaneSums {
  double moments[60] = {};
  double offsets[12] = {};
  double offset_square = 0.0;
  double target_magnitude = 0.0;
  double moments_error[60] = {};
  double offsets_error[12] = {};
  double offset_square_error = 0.0;
  double target_magnitude_error = 0.0;
};

// Columns a block: 9 KB, and their products 20 KB, in L1.
constexpr std::ptrdiff_t kBlock = 128;

// sum + error += addend: sum the rounded sum, error the accumulated roundings (Knuth's two-sum;
// exact in round-to-nearest without reassociation). For a double or, entry by entry, an Eigen
// matrix.
template <typename Value>
void twoSum(const Value& addend, Value& sum, Value& error) {
  const Value new_sum = sum + addend;
  const Value addend_part = new_sum - sum;
  error += (sum - (new_sum - addend_part)) + (addend - addend_part);
  sum = new_sum;
}

// One 3 x count array of doubles: column i at data + stride i.
struct Columns3 {
  const double* data;
  std::ptrdiff_t stride;
  const double* address(std::ptrdiff_t i) const { return data + i * stride; }
};

#if CERTREG_HAVE_AVX2_KERNELS
// Adds to `sums` the terms of columns 0 to count - 1: x - source_centre, y - target_centre and
// c the normal, with weight weights[i] (1 when weights is null). The columns ahead are
// prefetched.
void addPlanesAvx2(Columns3 x, Columns3 y, Columns3 normals, const double* weights,
                   std::ptrdiff_t count, const double* source_centre, const double* target_centre,
                   PlaneSums& sums);

// Whether this CPU runs addPlanesAvx512 (AVX2 and FMA, AVX-512 F and VL; checked once).
bool haveAvx512();

// addPlanesAvx2's sums, two columns a register: the same to rounding, in another order.
void addPlanesAvx512(Columns3 x, Columns3 y, Columns3 normals, const double* weights,
                     std::ptrdiff_t count, const double* source_centre, const double* target_centre,
                     PlaneSums& sums);
#endif

}  // namespace certreg::accumulation_kernels
