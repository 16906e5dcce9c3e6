#include "accumulation_kernels.hpp"

#if CERTREG_HAVE_AVX2_KERNELS
#include <immintrin.h>

#include <algorithm>
#endif

namespace certreg::accumulation_kernels {

#if CERTREG_HAVE_AVX2_KERNELS

namespace {

constexpr std::ptrdiff_t kBlock = 256;  // columns a block: 18 KB, within L1

// Column i in lanes 0 to 2 and 0 in lane 3, read without the memory past it.
__attribute__((target("avx2,fma"))) inline __m256d loadColumn(Columns3 columns, std::ptrdiff_t i) {
  return _mm256_maskload_pd(columns.address(i), _mm256_setr_epi64x(-1, -1, -1, 0));
}

// The centred x~ = (x - source_centre, 1) of column i, for source = (source_centre, -1) (lane
// 3: 0 - (-1) = 1).
__attribute__((target("avx2,fma"))) inline __m256d homogeneous(Columns3 x, std::ptrdiff_t i,
                                                               __m256d source) {
  return _mm256_sub_pd(loadColumn(x, i), source);
}

// The ten products p(x) of w x~ x~^T in three registers (lanes 10 and 11 unused):
// (w x0 x0, w x0 x1, w x0 x2, w x0 | w x1 x1, w x1 x2, w x1, w x2 x2 | w x2, w, -, -).
struct Products {
  __m256d part[3];
};
__attribute__((target("avx2,fma"))) inline Products products(__m256d xt, double weight) {
  const __m256d wxt = _mm256_mul_pd(_mm256_set1_pd(weight), xt);  // (w x0, w x1, w x2, w)
  return {{_mm256_mul_pd(_mm256_permute4x64_pd(wxt, 0x00), xt),
           _mm256_mul_pd(_mm256_permute4x64_pd(wxt, 0x95), _mm256_permute4x64_pd(xt, 0xB9)),
           _mm256_permute4x64_pd(wxt, 0xFE)}};
}

// moments[k] += p(x) q_k(c) over the block's columns, for the three products q_k = c_a c_b of
// the upper triangle of c c^T from position kFirst (0: c0 c0, c0 c1, c0 c2; 3: c1 c1, c1 c2,
// c2 c2): nine accumulators, in registers for the whole block.
template <int kFirst>
__attribute__((target("avx2,fma"))) inline void addMomentsBlock(Columns3 x, Columns3 normals,
                                                                const double* weights,
                                                                std::ptrdiff_t begin,
                                                                std::ptrdiff_t end, __m256d source,
                                                                __m256d (&moments)[3][3]) {
  // Named locals: GCC keeps an array of accumulators in memory, storing it at every term.
  __m256d m00 = moments[0][0], m01 = moments[0][1], m02 = moments[0][2];
  __m256d m10 = moments[1][0], m11 = moments[1][1], m12 = moments[1][2];
  __m256d m20 = moments[2][0], m21 = moments[2][1], m22 = moments[2][2];
  for (std::ptrdiff_t i = begin; i < end; ++i) {
    const double* c = normals.address(i);
    const Products p = products(homogeneous(x, i, source), weights == nullptr ? 1.0 : weights[i]);
    __m256d q0, q1, q2;
    if constexpr (kFirst == 0) {
      const __m256d c0 = _mm256_broadcast_sd(c);
      q0 = _mm256_mul_pd(c0, c0);
      q1 = _mm256_mul_pd(c0, _mm256_broadcast_sd(c + 1));
      q2 = _mm256_mul_pd(c0, _mm256_broadcast_sd(c + 2));
    } else {
      const __m256d c1 = _mm256_broadcast_sd(c + 1);
      const __m256d c2 = _mm256_broadcast_sd(c + 2);
      q0 = _mm256_mul_pd(c1, c1);
      q1 = _mm256_mul_pd(c1, c2);
      q2 = _mm256_mul_pd(c2, c2);
    }
    m00 = _mm256_fmadd_pd(p.part[0], q0, m00);
    m01 = _mm256_fmadd_pd(p.part[1], q0, m01);
    m02 = _mm256_fmadd_pd(p.part[2], q0, m02);
    m10 = _mm256_fmadd_pd(p.part[0], q1, m10);
    m11 = _mm256_fmadd_pd(p.part[1], q1, m11);
    m12 = _mm256_fmadd_pd(p.part[2], q1, m12);
    m20 = _mm256_fmadd_pd(p.part[0], q2, m20);
    m21 = _mm256_fmadd_pd(p.part[1], q2, m21);
    m22 = _mm256_fmadd_pd(p.part[2], q2, m22);
  }
  moments[0][0] = m00;
  moments[0][1] = m01;
  moments[0][2] = m02;
  moments[1][0] = m10;
  moments[1][1] = m11;
  moments[1][2] = m12;
  moments[2][0] = m20;
  moments[2][1] = m21;
  moments[2][2] = m22;
}

}  // namespace

// The sums stay in registers over a block of columns (term by term, the members are loaded and
// stored at every term). Their 21 registers and the products' would not fit in 16, so each block
// is passed over three times, in L1 after the first: the moments for c0 c0, c0 c1, c0 c2, then
// for the other three, then the offsets and offset_square (which prefetches the next block).
__attribute__((target("avx2,fma"))) void addPlanesAvx2(Columns3 x, Columns3 y, Columns3 normals,
                                                       const double* weights, std::ptrdiff_t count,
                                                       const double* source_centre,
                                                       const double* target_centre,
                                                       PlaneSums& sums) {
  __m256d first_moments[3][3];
  __m256d last_moments[3][3];
  for (int k = 0; k < 3; ++k) {
    for (int part = 0; part < 3; ++part) {
      first_moments[k][part] = _mm256_setzero_pd();
      last_moments[k][part] = _mm256_setzero_pd();
    }
  }
  __m256d offsets[3] = {_mm256_setzero_pd(), _mm256_setzero_pd(), _mm256_setzero_pd()};
  __m128d offset_square = _mm_setzero_pd();
  const __m256d source = _mm256_setr_pd(source_centre[0], source_centre[1], source_centre[2], -1.0);
  const __m256d target = _mm256_setr_pd(target_centre[0], target_centre[1], target_centre[2], 0.0);
  for (std::ptrdiff_t begin = 0; begin < count; begin += kBlock) {
    const std::ptrdiff_t end = std::min(count, begin + kBlock);
    addMomentsBlock<0>(x, normals, weights, begin, end, source, first_moments);
    addMomentsBlock<3>(x, normals, weights, begin, end, source, last_moments);
    for (std::ptrdiff_t i = begin; i < end; ++i) {
      if (i + kBlock < count) {  // the next block's columns, one block ahead
        _mm_prefetch(reinterpret_cast<const char*>(x.address(i + kBlock)), _MM_HINT_T0);
        _mm_prefetch(reinterpret_cast<const char*>(y.address(i + kBlock)), _MM_HINT_T0);
        _mm_prefetch(reinterpret_cast<const char*>(normals.address(i + kBlock)), _MM_HINT_T0);
      }
      // distance = c.y, offsets += distance (w x~) c^T, offset_square += w distance^2.
      const double* c = normals.address(i);
      const double weight = weights == nullptr ? 1.0 : weights[i];
      const __m256d yc = _mm256_sub_pd(loadColumn(y, i), target);
      const __m256d products_c_y = _mm256_mul_pd(loadColumn(normals, i), yc);
      __m128d distance =
          _mm_add_pd(_mm256_castpd256_pd128(products_c_y), _mm256_extractf128_pd(products_c_y, 1));
      distance = _mm_add_sd(distance, _mm_unpackhi_pd(distance, distance));
      const __m256d offset =
          _mm256_mul_pd(_mm256_broadcastsd_pd(distance),
                        _mm256_mul_pd(_mm256_set1_pd(weight), homogeneous(x, i, source)));
      for (int a = 0; a < 3; ++a) {
        offsets[a] = _mm256_fmadd_pd(offset, _mm256_broadcast_sd(c + a), offsets[a]);
      }
      offset_square =
          _mm_fmadd_sd(_mm_mul_sd(_mm_set_sd(weight), distance), distance, offset_square);
    }
  }
  alignas(32) double column[12];
  for (int k = 0; k < 3; ++k) {
    for (int half = 0; half < 2; ++half) {
      const __m256d(&moments)[3][3] = half == 0 ? first_moments : last_moments;
      for (int part = 0; part < 3; ++part) _mm256_store_pd(column + 4 * part, moments[k][part]);
      for (int i = 0; i < 10; ++i) sums.moments[10 * (3 * half + k) + i] += column[i];
    }
  }
  for (int a = 0; a < 3; ++a) {
    _mm256_store_pd(column, offsets[a]);
    for (int i = 0; i < 4; ++i) sums.offsets[4 * a + i] += column[i];
  }
  sums.offset_square += _mm_cvtsd_f64(offset_square);
}

#endif

}  // namespace certreg::accumulation_kernels
