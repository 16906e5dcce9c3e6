#include "accumulation_kernels.hpp"

#if CERTREG_HAVE_AVX2_KERNELS
#include <immintrin.h>

#include <algorithm>
#include <cmath>
#endif

namespace certreg::accumulation_kernels {

#if CERTREG_HAVE_AVX2_KERNELS

namespace {

// Column i of `count` in lanes 0 to 2 and 0 in lane 3, read without the memory past the last
// column: a full load and a blend below it (lane 3 is then the next column's first entry), a
// masked load for it.
__attribute__((target("avx2,fma"))) inline __m256d loadColumn(Columns3 columns, std::ptrdiff_t i,
                                                              std::ptrdiff_t count) {
  if (i + 1 < count) {
    return _mm256_blend_pd(_mm256_loadu_pd(columns.address(i)), _mm256_setzero_pd(), 0x8);
  }
  return _mm256_maskload_pd(columns.address(i), _mm256_setr_epi64x(-1, -1, -1, 0));
}

// The centred x~ = (x - source_centre, 1) of column i, for source = (source_centre, -1) (lane
// 3: 0 - (-1) = 1).
__attribute__((target("avx2,fma"))) inline __m256d homogeneous(Columns3 x, std::ptrdiff_t i,
                                                               std::ptrdiff_t count,
                                                               __m256d source) {
  return _mm256_sub_pd(loadColumn(x, i, count), source);
}

// The ten products p(x) of w x~ x~^T in two registers and a half:
// (w x0 x0, w x0 x1, w x0 x2, w x0 | w x1 x1, w x1 x2, w x1, w x2 x2 | w x2, w), and w x~ for
// the offsets. The half's products take 128-bit instructions, which AMD's Zen 1 runs at twice
// the rate of 256-bit ones.
struct Products {
  __m256d part[2];
  __m128d tail;
  __m256d weighted;
};
// Weight weights[i], or 1 when kWeighted is false (then no product by it).
template <bool kWeighted>
__attribute__((target("avx2,fma"))) inline Products products(__m256d xt, const double* weights,
                                                             std::ptrdiff_t i) {
  // (w x0, w x1, w x2, w)
  const __m256d wxt = kWeighted ? _mm256_mul_pd(_mm256_broadcast_sd(weights + i), xt) : xt;
  return {{_mm256_mul_pd(_mm256_permute4x64_pd(wxt, 0x00), xt),
           _mm256_mul_pd(_mm256_permute4x64_pd(wxt, 0x95), _mm256_permute4x64_pd(xt, 0xB9))},
          _mm256_extractf128_pd(wxt, 1),
          wxt};
}

// moments[k] += p(x) q_k(c) over the block's columns, for the three products q_k = c_a c_b of
// the upper triangle of c c^T from k = kFirst (0: c0 c0, c0 c1, c0 c2; 3: c1 c1, c1 c2, c2 c2):
// nine accumulators, in registers for the whole block. The first pass keeps the second's three
// products, formed in 128-bit and scalar instructions, in second_q (4 a column): the second pass
// then broadcasts them from memory instead of forming them in 256-bit ones (3 to 4% faster on
// Zen 1, the same products).
template <int kFirst, bool kWeighted>
__attribute__((target("avx2,fma"))) inline void addMomentsBlock(
    Columns3 x, Columns3 normals, const double* weights, std::ptrdiff_t begin, std::ptrdiff_t end,
    std::ptrdiff_t count, __m256d source, Products* block, double* second_q,
    __m256d (&moments)[6][3]) {
  __m256d* const first = moments[kFirst];
  __m256d* const second = moments[kFirst + 1];
  __m256d* const third = moments[kFirst + 2];
  // Named locals: GCC keeps an array of accumulators in memory, storing it at every term.
  __m256d m00 = first[0], m01 = first[1], m10 = second[0], m11 = second[1];
  __m256d m20 = third[0], m21 = third[1];
  __m128d m02 = _mm256_castpd256_pd128(first[2]), m12 = _mm256_castpd256_pd128(second[2]);
  __m128d m22 = _mm256_castpd256_pd128(third[2]);
  for (std::ptrdiff_t i = begin; i < end; ++i) {
    const double* c = normals.address(i);
    Products p;
    if constexpr (kFirst == 0) {
      p = products<kWeighted>(homogeneous(x, i, count, source), weights, i);
      block[i - begin] = p;
    } else {
      p = block[i - begin];
    }
    __m256d q0, q1, q2;
    double* const later = second_q + 4 * (i - begin);
    if constexpr (kFirst == 0) {
      const __m256d c0 = _mm256_broadcast_sd(c);
      q0 = _mm256_mul_pd(c0, c0);
      q1 = _mm256_mul_pd(c0, _mm256_broadcast_sd(c + 1));
      q2 = _mm256_mul_pd(c0, _mm256_broadcast_sd(c + 2));
      const __m128d c1_c2 = _mm_loadu_pd(c + 1);
      _mm_store_pd(later, _mm_mul_pd(_mm_movedup_pd(c1_c2), c1_c2));  // c1 c1, c1 c2
      later[2] = c[2] * c[2];
    } else {
      q0 = _mm256_broadcast_sd(later);
      q1 = _mm256_broadcast_sd(later + 1);
      q2 = _mm256_broadcast_sd(later + 2);
    }
    m00 = _mm256_fmadd_pd(p.part[0], q0, m00);
    m01 = _mm256_fmadd_pd(p.part[1], q0, m01);
    m02 = _mm_fmadd_pd(p.tail, _mm256_castpd256_pd128(q0), m02);
    m10 = _mm256_fmadd_pd(p.part[0], q1, m10);
    m11 = _mm256_fmadd_pd(p.part[1], q1, m11);
    m12 = _mm_fmadd_pd(p.tail, _mm256_castpd256_pd128(q1), m12);
    m20 = _mm256_fmadd_pd(p.part[0], q2, m20);
    m21 = _mm256_fmadd_pd(p.part[1], q2, m21);
    m22 = _mm_fmadd_pd(p.tail, _mm256_castpd256_pd128(q2), m22);
  }
  first[0] = m00;
  first[1] = m01;
  first[2] = _mm256_zextpd128_pd256(m02);
  second[0] = m10;
  second[1] = m11;
  second[2] = _mm256_zextpd128_pd256(m12);
  third[0] = m20;
  third[1] = m21;
  third[2] = _mm256_zextpd128_pd256(m22);
}

// offsets[a] += w (c.y) x~ c_a, offset_square += w (c.y)^2 and target_magnitude +=
// w (sum_a |c_a y_a|)^2 over the block's columns, with
// w x~ from the first pass and the sums in named registers as in addMomentsBlock; prefetches the
// next block's columns.
template <bool kWeighted>
__attribute__((target("avx2,fma"))) inline void addOffsetsBlock(
    Columns3 x, Columns3 y, Columns3 normals, const double* weights, std::ptrdiff_t begin,
    std::ptrdiff_t end, std::ptrdiff_t count, const double* target_centre, const Products* block,
    __m256d (&offsets)[3], double& offset_square, double& target_magnitude) {
  __m256d offset0 = offsets[0], offset1 = offsets[1], offset2 = offsets[2];
  double square = offset_square;
  double magnitude_square = target_magnitude;
  const double t0 = target_centre[0], t1 = target_centre[1], t2 = target_centre[2];
  for (std::ptrdiff_t i = begin; i < end; ++i) {
    if (i + kBlock < count) {  // the next block's columns, one block ahead
      _mm_prefetch(reinterpret_cast<const char*>(x.address(i + kBlock)), _MM_HINT_T0);
      _mm_prefetch(reinterpret_cast<const char*>(y.address(i + kBlock)), _MM_HINT_T0);
      _mm_prefetch(reinterpret_cast<const char*>(normals.address(i + kBlock)), _MM_HINT_T0);
    }
    const double* c = normals.address(i);
    // In scalars: about 8% of the kernel faster on Zen 1 than a 256-bit product and its sum.
    const double* target_point = y.address(i);
    const double product0 = c[0] * (target_point[0] - t0);
    const double product1 = c[1] * (target_point[1] - t1);
    const double product2 = c[2] * (target_point[2] - t2);
    const double distance = product0 + product1 + product2;
    const double magnitude = std::abs(product0) + std::abs(product1) + std::abs(product2);
    const __m256d offset = _mm256_mul_pd(_mm256_set1_pd(distance), block[i - begin].weighted);
    offset0 = _mm256_fmadd_pd(offset, _mm256_broadcast_sd(c), offset0);
    offset1 = _mm256_fmadd_pd(offset, _mm256_broadcast_sd(c + 1), offset1);
    offset2 = _mm256_fmadd_pd(offset, _mm256_broadcast_sd(c + 2), offset2);
    square += kWeighted ? weights[i] * distance * distance : distance * distance;
    magnitude_square += kWeighted ? weights[i] * magnitude * magnitude : magnitude * magnitude;
  }
  offsets[0] = offset0;
  offsets[1] = offset1;
  offsets[2] = offset2;
  offset_square = square;
  target_magnitude = magnitude_square;
}

// A block's or a batch's sums in registers: moments[k] holds column k of the 10 x 6 moments in
// its lanes 0 to 9, offsets[a] column a of the 4 x 3 offsets.
struct SumRegisters {
  __m256d moments[6][3];
  __m256d offsets[3];
  double offset_square;
  double target_magnitude;
};

__attribute__((target("avx2,fma"))) inline void setZero(SumRegisters& sums) {
  for (auto& products_of_q : sums.moments) {
    for (__m256d& part : products_of_q) part = _mm256_setzero_pd();
  }
  for (__m256d& offset : sums.offsets) offset = _mm256_setzero_pd();
  sums.offset_square = 0.0;
  sums.target_magnitude = 0.0;
}

// twoSum lane by lane.
__attribute__((target("avx2,fma"))) inline void twoSumLanes(__m256d addend, __m256d& sum,
                                                            __m256d& error) {
  const __m256d new_sum = _mm256_add_pd(sum, addend);
  const __m256d addend_part = _mm256_sub_pd(new_sum, sum);
  error =
      _mm256_add_pd(error, _mm256_add_pd(_mm256_sub_pd(sum, _mm256_sub_pd(new_sum, addend_part)),
                                         _mm256_sub_pd(addend, addend_part)));
  sum = new_sum;
}

// A block's sums added to the batch's, and their roundings to the batch's errors.
__attribute__((target("avx2,fma"))) inline void addBlock(const SumRegisters& block,
                                                         SumRegisters& sum, SumRegisters& error) {
  for (int k = 0; k < 6; ++k) {
    for (int part = 0; part < 3; ++part) {
      twoSumLanes(block.moments[k][part], sum.moments[k][part], error.moments[k][part]);
    }
  }
  for (int a = 0; a < 3; ++a) twoSumLanes(block.offsets[a], sum.offsets[a], error.offsets[a]);
  twoSum(block.offset_square, sum.offset_square, error.offset_square);
  twoSum(block.target_magnitude, sum.target_magnitude, error.target_magnitude);
}

// Adds the batch's sums and errors in registers to `sums`.
__attribute__((target("avx2,fma"))) inline void addRegisters(const SumRegisters& sum,
                                                             const SumRegisters& error,
                                                             PlaneSums& sums) {
  alignas(32) double column[12], column_error[12];
  for (int k = 0; k < 6; ++k) {
    for (int part = 0; part < 3; ++part) {
      _mm256_store_pd(column + 4 * part, sum.moments[k][part]);
      _mm256_store_pd(column_error + 4 * part, error.moments[k][part]);
    }
    for (int i = 0; i < 10; ++i) {
      twoSum(column[i], sums.moments[10 * k + i], sums.moments_error[10 * k + i]);
      sums.moments_error[10 * k + i] += column_error[i];
    }
  }
  for (int a = 0; a < 3; ++a) {
    _mm256_store_pd(column, sum.offsets[a]);
    _mm256_store_pd(column_error, error.offsets[a]);
    for (int i = 0; i < 4; ++i) {
      twoSum(column[i], sums.offsets[4 * a + i], sums.offsets_error[4 * a + i]);
      sums.offsets_error[4 * a + i] += column_error[i];
    }
  }
  twoSum(sum.offset_square, sums.offset_square, sums.offset_square_error);
  sums.offset_square_error += error.offset_square;
  twoSum(sum.target_magnitude, sums.target_magnitude, sums.target_magnitude_error);
  sums.target_magnitude_error += error.target_magnitude;
}

// The sums stay in registers over a block of columns (term by term, the members are loaded and
// stored at every term). Their 21 registers and the products' would not fit in 16, so each block
// is passed over three times, in L1 after the first: the moments for c0 c0, c0 c1, c0 c2 (keeping
// the block's products p(x)), then for the other three from the kept products, then the offsets
// and offset_square (which prefetches the next block). On an AMD EPYC (Zen 1) this runs at about
// twice the speed of masked loads with the products formed in every pass. Without weights
// (kWeighted false) no product by them: 7% faster there.
template <bool kWeighted>
__attribute__((target("avx2,fma"))) inline void addPlanesWeighted(
    Columns3 x, Columns3 y, Columns3 normals, const double* weights, std::ptrdiff_t count,
    const double* source_centre, const double* target_centre, PlaneSums& sums) {
  SumRegisters sum, error, block_sum;
  setZero(sum);
  setZero(error);
  Products block[kBlock];  // the block's products p(x), from the first pass for the second
  alignas(32) double second_q[4 * kBlock];  // and its columns' c1 c1, c1 c2, c2 c2
  const __m256d source = _mm256_setr_pd(source_centre[0], source_centre[1], source_centre[2], -1.0);
  for (std::ptrdiff_t begin = 0; begin < count; begin += kBlock) {
    const std::ptrdiff_t end = std::min(count, begin + kBlock);
    setZero(block_sum);
    addMomentsBlock<0, kWeighted>(x, normals, weights, begin, end, count, source, block, second_q,
                                  block_sum.moments);
    addMomentsBlock<3, kWeighted>(x, normals, weights, begin, end, count, source, block, second_q,
                                  block_sum.moments);
    addOffsetsBlock<kWeighted>(x, y, normals, weights, begin, end, count, target_centre, block,
                               block_sum.offsets, block_sum.offset_square,
                               block_sum.target_magnitude);
    addBlock(block_sum, sum, error);
  }
  addRegisters(sum, error, sums);
}

}  // namespace

__attribute__((target("avx2,fma"))) void addPlanesAvx2(Columns3 x, Columns3 y, Columns3 normals,
                                                       const double* weights, std::ptrdiff_t count,
                                                       const double* source_centre,
                                                       const double* target_centre,
                                                       PlaneSums& sums) {
  if (weights == nullptr) {
    addPlanesWeighted<false>(x, y, normals, weights, count, source_centre, target_centre, sums);
  } else {
    addPlanesWeighted<true>(x, y, normals, weights, count, source_centre, target_centre, sums);
  }
}

bool haveAvx512() {
  static const bool available = sdp_kernels::haveAvx2() && __builtin_cpu_supports("avx512f") &&
                                __builtin_cpu_supports("avx512vl");
  return available;
}

namespace {

#define CERTREG_AVX512 __attribute__((target("avx512f,avx512vl,avx2,fma")))

// GCC 12's unmasked forms of these intrinsics read an undefined register (and warn); the masked
// forms with every lane set are the same instructions.
template <int kLanes>
CERTREG_AVX512 inline __m512d permuteInHalves(__m512d v) {
  return _mm512_maskz_permutex_pd(0xFF, v, kLanes);
}
CERTREG_AVX512 inline __m512d halves(__m256d first, __m256d next) {
  return _mm512_maskz_insertf64x4(0xFF, _mm512_castpd256_pd512(first), next, 1);
}

// Columns i and i + 1 by loadColumn, in the two halves; the upper half 0 when
// there is no column i + 1.
CERTREG_AVX512 inline __m512d loadPair(Columns3 columns, std::ptrdiff_t i, std::ptrdiff_t count) {
  return halves(loadColumn(columns, i, count),
                i + 1 < count ? loadColumn(columns, i + 1, count) : _mm256_setzero_pd());
}

// m0, m1, m2 += p0 q, p1 q, p2 q: the three parts of p(x) times one product q_k(c).
CERTREG_AVX512 inline void addProducts(__m512d p0, __m512d p1, __m512d p2, __m512d q, __m512d& m0,
                                       __m512d& m1, __m512d& m2) {
  m0 = _mm512_fmadd_pd(p0, q, m0);
  m1 = _mm512_fmadd_pd(p1, q, m1);
  m2 = _mm512_fmadd_pd(p2, q, m2);
}

// The sum of a register's two halves.
CERTREG_AVX512 inline __m256d foldHalves(__m512d v) {
  return _mm256_add_pd(_mm512_maskz_extractf64x4_pd(0xF, v, 0),
                       _mm512_maskz_extractf64x4_pd(0xF, v, 1));
}

}  // namespace

// addPlanesAvx2's arithmetic on two columns at once, one in each half of a 512-bit register
// (the permutes within each half act as addPlanesAvx2's _mm256_permute4x64_pd).
// Its 22 sums and their operands fit in 32 registers, so one pass suffices.
CERTREG_AVX512 void addPlanesAvx512(Columns3 x, Columns3 y, Columns3 normals, const double* weights,
                                    std::ptrdiff_t count, const double* source_centre,
                                    const double* target_centre, PlaneSums& sums) {
  const __m256d source_half =
      _mm256_setr_pd(source_centre[0], source_centre[1], source_centre[2], -1.0);
  const __m256d target_half =
      _mm256_setr_pd(target_centre[0], target_centre[1], target_centre[2], 0.0);
  const __m512d source = halves(source_half, source_half);
  const __m512d target = halves(target_half, target_half);
  SumRegisters sum, error, block_sum;
  setZero(sum);
  setZero(error);
  static_assert(kBlock % 2 == 0, "a pair of columns never straddles two blocks");
  for (std::ptrdiff_t begin = 0; begin < count; begin += kBlock) {
    // Named locals: GCC keeps an array of accumulators in memory, storing it at every term.
    // m<k><part>: product q_k(c) (c0 c0, c0 c1, c0 c2, c1 c1, c1 c2, c2 c2) times p(x) part.
    __m512d m00 = _mm512_setzero_pd(), m01 = m00, m02 = m00, m10 = m00, m11 = m00, m12 = m00;
    __m512d m20 = m00, m21 = m00, m22 = m00, m30 = m00, m31 = m00, m32 = m00;
    __m512d m40 = m00, m41 = m00, m42 = m00, m50 = m00, m51 = m00, m52 = m00;
    __m512d offset0 = m00, offset1 = m00, offset2 = m00, offset_square = m00;
    __m512d target_magnitude = m00;
    const std::ptrdiff_t end = std::min(count, begin + kBlock);
    for (std::ptrdiff_t i = begin; i < end; i += 2) {
      const bool second = i + 1 < count;  // else the upper half has weight 0 and adds nothing
      const double first_weight = weights == nullptr ? 1.0 : weights[i];
      const double next_weight = !second ? 0.0 : weights == nullptr ? 1.0 : weights[i + 1];
      const __m512d weight = halves(_mm256_set1_pd(first_weight), _mm256_set1_pd(next_weight));
      const __m512d xt = _mm512_sub_pd(loadPair(x, i, count), source);
      const __m512d c = loadPair(normals, i, count);
      const __m512d wxt = _mm512_mul_pd(weight, xt);
      const __m512d p0 = _mm512_mul_pd(permuteInHalves<0x00>(wxt), xt);
      const __m512d p1 = _mm512_mul_pd(permuteInHalves<0x95>(wxt), permuteInHalves<0xB9>(xt));
      const __m512d p2 = permuteInHalves<0xFE>(wxt);
      const __m512d c0 = permuteInHalves<0x00>(c);
      const __m512d c1 = permuteInHalves<0x55>(c);
      const __m512d c2 = permuteInHalves<0xAA>(c);
      addProducts(p0, p1, p2, _mm512_mul_pd(c0, c0), m00, m01, m02);
      addProducts(p0, p1, p2, _mm512_mul_pd(c0, c1), m10, m11, m12);
      addProducts(p0, p1, p2, _mm512_mul_pd(c0, c2), m20, m21, m22);
      addProducts(p0, p1, p2, _mm512_mul_pd(c1, c1), m30, m31, m32);
      addProducts(p0, p1, p2, _mm512_mul_pd(c1, c2), m40, m41, m42);
      addProducts(p0, p1, p2, _mm512_mul_pd(c2, c2), m50, m51, m52);
      // distance = c.y (c's lane 3 is 0), summed across each half and broadcast within it.
      __m512d products_c_y = _mm512_mul_pd(c, _mm512_sub_pd(loadPair(y, i, count), target));
      __m512d magnitudes = _mm512_abs_pd(products_c_y);
      products_c_y = _mm512_add_pd(products_c_y, permuteInHalves<0xB1>(products_c_y));
      const __m512d distance = _mm512_add_pd(products_c_y, permuteInHalves<0x4E>(products_c_y));
      magnitudes = _mm512_add_pd(magnitudes, permuteInHalves<0xB1>(magnitudes));
      const __m512d magnitude = _mm512_add_pd(magnitudes, permuteInHalves<0x4E>(magnitudes));
      const __m512d offset = _mm512_mul_pd(distance, wxt);
      offset0 = _mm512_fmadd_pd(offset, c0, offset0);
      offset1 = _mm512_fmadd_pd(offset, c1, offset1);
      offset2 = _mm512_fmadd_pd(offset, c2, offset2);
      offset_square = _mm512_fmadd_pd(_mm512_mul_pd(weight, distance), distance, offset_square);
      target_magnitude =
          _mm512_fmadd_pd(_mm512_mul_pd(weight, magnitude), magnitude, target_magnitude);
    }
    const __m512d moments[6][3] = {{m00, m01, m02}, {m10, m11, m12}, {m20, m21, m22},
                                   {m30, m31, m32}, {m40, m41, m42}, {m50, m51, m52}};
    for (int k = 0; k < 6; ++k) {
      for (int part = 0; part < 3; ++part) {
        block_sum.moments[k][part] = foldHalves(moments[k][part]);
      }
    }
    block_sum.offsets[0] = foldHalves(offset0);
    block_sum.offsets[1] = foldHalves(offset1);
    block_sum.offsets[2] = foldHalves(offset2);
    // Every lane of a half holds its sum.
    block_sum.offset_square = _mm256_cvtsd_f64(foldHalves(offset_square));
    block_sum.target_magnitude = _mm256_cvtsd_f64(foldHalves(target_magnitude));
    addBlock(block_sum, sum, error);
  }
  addRegisters(sum, error, sums);
}

#undef CERTREG_AVX512

#endif

}  // namespace certreg::accumulation_kernels
