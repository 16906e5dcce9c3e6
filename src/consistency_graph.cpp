#include "consistency_graph.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

// On x86-64 the bit counts are compiled twice, with the popcount instruction and without, the
// version for the CPU chosen when the library loads; the pair test has AVX2 and AVX-512
// versions, chosen at run time.
#if defined(__x86_64__) && defined(__GNUC__) && defined(__ELF__)
#include <immintrin.h>
#define CERTREG_WITH_POPCNT_CLONE __attribute__((target_clones("popcnt", "default")))
#define CERTREG_HAVE_AVX2_PAIR_TEST 1
#else
#define CERTREG_WITH_POPCNT_CLONE
#define CERTREG_HAVE_AVX2_PAIR_TEST 0
#endif

namespace certreg {
namespace {

// Rows whose degrees estimate the density before the graph is built.
constexpr int kDensitySampleRows = 32;

// 64 consecutive vertices b and one vertex a of the pair test, in structure-of-arrays form.
struct PairBlock {
  const double* x[3];
  const double* y[3];
  const double* slack;
  double xa[3], ya[3], slack_a;
};

// Bit k: whether a ~ b for the block's vertex k. a ~ b when |dx - dy| <= s, dx = ||x_a - x_b||,
// dy = ||y_a - y_b||, s = slack_a + slack_b; without square roots: dx^2 + dy^2 - s^2 <= 2 dx dy,
// that is, its left side is negative or its square is at most 4 dx^2 dy^2. Symmetric in a and b,
// bit for bit (the same operations on the same values).
std::uint64_t consistentBits(const PairBlock& p) {
  double margin[64];  // consistent when >= 0
  for (int k = 0; k < 64; ++k) {
    const double dx0 = p.x[0][k] - p.xa[0], dx1 = p.x[1][k] - p.xa[1], dx2 = p.x[2][k] - p.xa[2];
    const double dy0 = p.y[0][k] - p.ya[0], dy1 = p.y[1][k] - p.ya[1], dy2 = p.y[2][k] - p.ya[2];
    const double sx = dx0 * dx0 + dx1 * dx1 + dx2 * dx2;
    const double sy = dy0 * dy0 + dy1 * dy1 + dy2 * dy2;
    const double s = p.slack_a + p.slack[k];
    const double left = sx + sy - s * s;
    margin[k] = std::max(-left, 4.0 * sx * sy - left * left);
  }
  std::uint64_t bits = 0;
  for (int k = 0; k < 64; ++k) bits |= static_cast<std::uint64_t>(margin[k] >= 0.0) << k;
  return bits;
}

#if CERTREG_HAVE_AVX2_PAIR_TEST
__attribute__((target("avx2"))) inline __m256d squaredNorm(__m256d d0, __m256d d1, __m256d d2) {
  return _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(d0, d0), _mm256_mul_pd(d1, d1)),
                       _mm256_mul_pd(d2, d2));
}

// consistentBits four pairs at a time: the same operations in the same order (no FMA), so the
// same bits (max differs from std::max only in the sign of a zero, which >= 0 accepts either way).
__attribute__((target("avx2"))) std::uint64_t consistentBitsAvx2(const PairBlock& p) {
  const __m256d xa0 = _mm256_set1_pd(p.xa[0]), xa1 = _mm256_set1_pd(p.xa[1]),
                xa2 = _mm256_set1_pd(p.xa[2]);
  const __m256d ya0 = _mm256_set1_pd(p.ya[0]), ya1 = _mm256_set1_pd(p.ya[1]),
                ya2 = _mm256_set1_pd(p.ya[2]);
  const __m256d slack_a = _mm256_set1_pd(p.slack_a), four = _mm256_set1_pd(4.0);
  const __m256d sign = _mm256_set1_pd(-0.0), zero = _mm256_setzero_pd();
  std::uint64_t bits = 0;
  for (int k = 0; k < 64; k += 4) {
    const __m256d sx = squaredNorm(_mm256_sub_pd(_mm256_loadu_pd(p.x[0] + k), xa0),
                                   _mm256_sub_pd(_mm256_loadu_pd(p.x[1] + k), xa1),
                                   _mm256_sub_pd(_mm256_loadu_pd(p.x[2] + k), xa2));
    const __m256d sy = squaredNorm(_mm256_sub_pd(_mm256_loadu_pd(p.y[0] + k), ya0),
                                   _mm256_sub_pd(_mm256_loadu_pd(p.y[1] + k), ya1),
                                   _mm256_sub_pd(_mm256_loadu_pd(p.y[2] + k), ya2));
    const __m256d s = _mm256_add_pd(slack_a, _mm256_loadu_pd(p.slack + k));
    const __m256d left = _mm256_sub_pd(_mm256_add_pd(sx, sy), _mm256_mul_pd(s, s));
    const __m256d margin = _mm256_max_pd(
        _mm256_xor_pd(left, sign),
        _mm256_sub_pd(_mm256_mul_pd(_mm256_mul_pd(four, sx), sy), _mm256_mul_pd(left, left)));
    const int consistent = _mm256_movemask_pd(_mm256_cmp_pd(margin, zero, _CMP_GE_OQ));
    bits |= static_cast<std::uint64_t>(consistent) << k;
  }
  return bits;
}

__attribute__((target("avx512f"))) inline __m512d squaredNorm(__m512d d0, __m512d d1, __m512d d2) {
  return _mm512_add_pd(_mm512_add_pd(_mm512_mul_pd(d0, d0), _mm512_mul_pd(d1, d1)),
                       _mm512_mul_pd(d2, d2));
}

// consistentBitsAvx2 eight pairs at a time, the same bits (-left as 0 - left: its zeros may
// differ in sign only).
__attribute__((target("avx512f"))) std::uint64_t consistentBitsAvx512(const PairBlock& p) {
  const __m512d xa0 = _mm512_set1_pd(p.xa[0]), xa1 = _mm512_set1_pd(p.xa[1]),
                xa2 = _mm512_set1_pd(p.xa[2]);
  const __m512d ya0 = _mm512_set1_pd(p.ya[0]), ya1 = _mm512_set1_pd(p.ya[1]),
                ya2 = _mm512_set1_pd(p.ya[2]);
  const __m512d slack_a = _mm512_set1_pd(p.slack_a), four = _mm512_set1_pd(4.0);
  const __m512d zero = _mm512_setzero_pd();
  std::uint64_t bits = 0;
  for (int k = 0; k < 64; k += 8) {
    const __m512d sx = squaredNorm(_mm512_sub_pd(_mm512_loadu_pd(p.x[0] + k), xa0),
                                   _mm512_sub_pd(_mm512_loadu_pd(p.x[1] + k), xa1),
                                   _mm512_sub_pd(_mm512_loadu_pd(p.x[2] + k), xa2));
    const __m512d sy = squaredNorm(_mm512_sub_pd(_mm512_loadu_pd(p.y[0] + k), ya0),
                                   _mm512_sub_pd(_mm512_loadu_pd(p.y[1] + k), ya1),
                                   _mm512_sub_pd(_mm512_loadu_pd(p.y[2] + k), ya2));
    const __m512d s = _mm512_add_pd(slack_a, _mm512_loadu_pd(p.slack + k));
    const __m512d left = _mm512_sub_pd(_mm512_add_pd(sx, sy), _mm512_mul_pd(s, s));
    // The zero-masked max of every lane: GCC 12's _mm512_max_pd warns of its undefined source.
    const __m512d margin = _mm512_maskz_max_pd(
        static_cast<__mmask8>(0xFF), _mm512_sub_pd(zero, left),
        _mm512_sub_pd(_mm512_mul_pd(_mm512_mul_pd(four, sx), sy), _mm512_mul_pd(left, left)));
    const __mmask8 consistent = _mm512_cmp_pd_mask(margin, zero, _CMP_GE_OQ);
    bits |= static_cast<std::uint64_t>(consistent) << k;
  }
  return bits;
}
#endif

// The pairwise test of the consistency graph over the points in structure-of-arrays form,
// padded to whole words of 64 (the test runs over such blocks, vectorised).
class PairTest {
 public:
  explicit PairTest(const ConsistencyGraph& graph)
      : n_(graph.vertices()), data_(7, (n_ + 63) / 64 * 64) {
    data_.setZero();
    data_.topLeftCorner(3, n_) = graph.x;
    data_.block(3, 0, 3, n_) = graph.y;
    data_.row(6).head(n_) = graph.slack.transpose();
  }

  // Bit k: whether a ~ b for b = 64 block + k, b != a, b < n (consistentBits).
  std::uint64_t word(Eigen::Index a, Eigen::Index block) const {
    const Eigen::Index first = block * 64;
    const PairBlock pair{{&data_(0, first), &data_(1, first), &data_(2, first)},
                         {&data_(3, first), &data_(4, first), &data_(5, first)},
                         &data_(6, first),
                         {data_(0, a), data_(1, a), data_(2, a)},
                         {data_(3, a), data_(4, a), data_(5, a)},
                         data_(6, a)};
#if CERTREG_HAVE_AVX2_PAIR_TEST
    std::uint64_t bits = avx512_ ? consistentBitsAvx512(pair)
                         : avx2_ ? consistentBitsAvx2(pair)
                                 : consistentBits(pair);
#else
    std::uint64_t bits = consistentBits(pair);
#endif
    if (a / 64 == block) bits &= ~(std::uint64_t{1} << (a % 64));
    if (first + 64 > n_) bits &= ~std::uint64_t{0} >> (first + 64 - n_);
    return bits;
  }

 private:
  Eigen::Index n_;
  Eigen::Matrix<double, 7, Eigen::Dynamic, Eigen::RowMajor> data_;
#if CERTREG_HAVE_AVX2_PAIR_TEST
  bool avx2_ = __builtin_cpu_supports("avx2");
  bool avx512_ = __builtin_cpu_supports("avx512f");
#endif
};

// The vertices of the correspondences, without their graph.
ConsistencyGraph consistencyPoints(const std::vector<Correspondence>& correspondences,
                                   const std::vector<double>& c2, const GraphSettings& settings) {
  ConsistencyGraph graph;
  for (std::size_t i = 0; i < correspondences.size(); ++i) {
    if (isGraphVertex(correspondences[i], settings)) graph.points.push_back(i);
  }
  const auto n = static_cast<Eigen::Index>(graph.points.size());
  graph.x.resize(3, n);
  graph.y.resize(3, n);
  graph.slack.resize(n);
  for (Eigen::Index a = 0; a < n; ++a) {
    const std::size_t i = graph.points[static_cast<std::size_t>(a)];
    graph.x.col(a) = correspondences[i].source_point;
    graph.y.col(a) = correspondences[i].target_point;
    graph.slack(a) = isPlainPoint(correspondences[i]) ? std::sqrt(c2[i] / correspondences[i].weight)
                                                      : settings.anchor_bound;
  }
  graph.words = static_cast<int>((n + 63) / 64);
  return graph;
}

// The fraction of consistent pairs, estimated from the rows of kDensitySampleRows vertices
// evenly spaced (the whole graph when it has no more).
double sampledDensity(const ConsistencyGraph& graph, const PairTest& test) {
  const int n = graph.vertices();
  const int rows = std::min(n, kDensitySampleRows);
  std::int64_t edges = 0;
  for (int k = 0; k < rows; ++k) {
    const Eigen::Index a = static_cast<Eigen::Index>(k) * n / rows;
    for (Eigen::Index block = 0; block < graph.words; ++block) {
      const std::uint64_t word = test.word(a, block);
      edges += countBits(&word, 1);
    }
  }
  return static_cast<double>(edges) / (static_cast<double>(rows) * (n - 1));
}

// Transposes the 64 x 64 bit matrix whose row r is word r, column c its bit c.
void transposeBits(std::uint64_t (&bits)[64]) {
  std::uint64_t mask = 0x00000000FFFFFFFFu;
  for (int j = 32; j != 0; j >>= 1, mask ^= mask << j) {
    for (int k = 0; k < 64; k = ((k | j) + 1) & ~j) {
      const std::uint64_t swap = ((bits[k] >> j) ^ bits[k | j]) & mask;
      bits[k] ^= swap << j;
      bits[k | j] ^= swap;
    }
  }
}

// The rows, by 64 x 64 tiles: each pair of blocks A < B is tested once, rows of A against B,
// and its transpose is rows of B against A.
void buildRows(ConsistencyGraph& graph, const PairTest& test) {
  const int n = graph.vertices();
  const int words = graph.words;
  graph.rows.assign(static_cast<std::size_t>(n) * words, 0);
  std::uint64_t tile[64];
  for (int a_block = 0; a_block < words; ++a_block) {
    for (int b_block = a_block; b_block < words; ++b_block) {
      for (int k = 0; k < 64; ++k) {
        const int a = 64 * a_block + k;
        tile[k] = a < n ? test.word(a, b_block) : 0;
        if (a < n) graph.rows[static_cast<std::size_t>(a) * words + b_block] = tile[k];
      }
      if (b_block == a_block) continue;
      transposeBits(tile);
      for (int k = 0; k < 64 && 64 * b_block + k < n; ++k) {
        graph.rows[static_cast<std::size_t>(64 * b_block + k) * words + a_block] = tile[k];
      }
    }
  }
}

}  // namespace

CERTREG_WITH_POPCNT_CLONE int countBits(const std::uint64_t* a, int words) {
  int count = 0;
  for (int k = 0; k < words; ++k) count += __builtin_popcountll(a[k]);
  return count;
}

CERTREG_WITH_POPCNT_CLONE int countCommon(const std::uint64_t* a, const std::uint64_t* b,
                                          int words) {
  int count = 0;
  for (int k = 0; k < words; ++k) count += __builtin_popcountll(a[k] & b[k]);
  return count;
}

bool isPlainPoint(const Correspondence& c) {
  return c.type == PrimitiveType::kPoint && !c.information && c.weight > 0.0;
}

bool isGraphVertex(const Correspondence& c, const GraphSettings& settings) {
  return isPlainPoint(c) ||
         (settings.anchor_bound > 0.0 && c.type != PrimitiveType::kPoint && c.weight > 0.0);
}

std::int64_t ConsistencyGraph::edges() const {
  std::int64_t count = 0;
  for (int v = 0; v < vertices(); ++v) count += countBits(row(v), words);
  return count;
}

double ConsistencyGraph::density() const {
  const double pairs = static_cast<double>(vertices()) * (vertices() - 1);
  return pairs > 0.0 ? static_cast<double>(edges()) / pairs : 0.0;
}

ConsistencyGraph consistencyGraph(const std::vector<Correspondence>& correspondences,
                                  const std::vector<double>& c2, const GraphSettings& settings) {
  ConsistencyGraph graph = consistencyPoints(correspondences, c2, settings);
  if (graph.vertices() < 2) return graph;
  const PairTest test(graph);
  if (sampledDensity(graph, test) > settings.max_density) return graph;
  buildRows(graph, test);
  return graph;
}

std::vector<int> verticesByDegree(const ConsistencyGraph& graph) {
  std::vector<int> degree(graph.points.size(), 0);
  for (int v = 0; v < graph.vertices(); ++v) {
    degree[v] = countBits(graph.row(v), graph.words);
  }
  std::vector<int> order(graph.points.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return degree[a] > degree[b]; });
  return order;
}

}  // namespace certreg
