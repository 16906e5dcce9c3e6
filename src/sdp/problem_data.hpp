#pragma once

#include <Eigen/Core>

#include "certreg/sdp_solver.hpp"
#include "sdp/small_dense.hpp"

namespace certreg::sdp {

// What the phases of one solve read: the SDP's C at the compile-time size, b, their norms, the
// settings and the kernels.
template <int N>
struct ProblemData {
  const SquareMatrix<N>& C;
  const Eigen::VectorXd& b;
  double norm_b;
  double norm_C;
  const SdpSettings& settings;
  bool use_avx2;  // SdpKernels::kFastest on a CPU with AVX2 and FMA
};

}  // namespace certreg::sdp
