#pragma once

// The SDP solver's kernels in AVX2 and FMA, for the CPUs that have them, chosen at run time:
// the library is compiled for baseline x86-64, so Eigen's types keep the alignment that code
// compiled without AVX expects (a library built for AVX throughout breaks it for such code).
// Matrices are column-major arrays of doubles, 10 x 10 or m x m.

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define CERTREG_HAVE_AVX2_KERNELS 1
#else
#define CERTREG_HAVE_AVX2_KERNELS 0
#endif

#include <array>

namespace certreg::sdp_kernels {

// Which entries of the right factor of a product are zero: none, those below its diagonal, or
// those above.
enum class Shape { kFull, kUpperTriangular, kLowerTriangular };

// A nonzero of a symmetric constraint matrix, both triangles listed.
struct Term {
  int row;
  int col;
  double value;
  int transposed;  // offset of (col, row) in a column-major n x n matrix
};

// The same element of two matrices, one in each lane.
using Pair = std::array<double, 2>;

// Whether this CPU runs the AVX2 kernels (checked once).
bool haveAvx2();

#if CERTREG_HAVE_AVX2_KERNELS
// C = A B over the nonzeros of B that `shape` allows.
void multiplyAvx2(const double* A, const double* B, double* C, Shape shape);

// G = W W^T for a column-major 10 x m W: column j of G sums W(j, k) W(:, k) over k.
void gramAvx2(const double* W, int m, double* G);

// B = X A S^-1 for A given by its `count` terms: column j of B sums, over the terms (r, s, a),
// a S^-1(s, j) X(:, r).
void sandwichAvx2(const Term* terms, int count, const double* X, const double* S_inv, double* B);

// The Cholesky factor L of a column-major m x m matrix H, in place in its lower triangle and, as
// L^T, in its strict upper triangle (column i holds row i of L), column by column
// (left-looking). False when a pivot is not positive (or not a number): H is not numerically
// positive definite.
bool choleskyAvx2(double* H, int m);

// The Cholesky factor L of a column-major 10 x 10 matrix A, in place in its lower triangle (the
// strict upper triangle is overwritten), by the recurrence of A = L D L^T: pivot j updates the
// columns to its right with 1 / d_j, and the square roots scale L's columns afterwards, off that
// chain of dependent operations (about twice as fast as Eigen's LLT at 10 x 10; the rounding
// differs). False when a pivot is not positive (or not a number).
bool cholesky10Avx2(double* A);

// Two symmetric n x n matrices reduced to tridiagonal form in lockstep, as
// sdp::StepLengths::tridiagonalize does (its comment gives the method): a[j * n + i] holds element
// (i, j), i >= j, of both (lane p the p-th matrix) and is overwritten; v and w are n pairs of
// workspace; diagonal[i] and off_diagonal[i] receive both matrices' T(i, i) and T(i + 1, i). Each
// pair of lanes in one 128-bit register, the updates fused (the rounding differs from the portable
// loops').
void tridiagonalizePairsAvx2(Pair* a, Pair* v, Pair* w, int n, Pair* diagonal, Pair* off_diagonal);

// x = H^-1 x for H = L L^T, given column-major m x m as choleskyAvx2 leaves it (L below the
// diagonal and on it, L^T above) and reciprocal = 1 / diag(L): two triangular solves, a column
// at a time.
void solveCholeskyAvx2(const double* factors, const double* reciprocal, double* x, int m);
#endif

}  // namespace certreg::sdp_kernels
