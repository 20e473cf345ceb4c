#include "tetdeform/flip_bound.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "matrix3.h"
#include "parallel.h"
#include "tetdeform/tet_mesh.h"

namespace tetdeform {

namespace {

// p(a) = 1 + c1 a + c2 a^2 + c3 a^3, i.e. det(D + a E) / det(D).
struct Cubic {
  double c1, c2, c3;
  double operator()(double a) const { return 1.0 + a * (c1 + a * (c2 + a * c3)); }
};

// Roots of A a^2 + B a + C in the numerically stable form; A may be zero (then one root).
int quadraticRoots(double A, double B, double C, double roots[2]) {
  if (A == 0.0 && B == 0.0) return 0;
  const double disc = B * B - 4.0 * A * C;
  if (disc < 0.0) return 0;
  const double q = -0.5 * (B + std::copysign(std::sqrt(disc), B));
  int n = 0;
  if (A != 0.0) roots[n++] = q / A;
  if (q != 0.0) roots[n++] = C / q;
  return n;
}

// Largest a in [lo, hi] with p > 0, given p(lo) > 0 >= p(hi) and p monotone on the interval.
double bisect(const Cubic& p, double lo, double hi) {
  for (int it = 0; it < 200 && hi - lo > 1e-16 * hi; ++it) {
    const double mid = 0.5 * (lo + hi);
    (p(mid) > 0.0 ? lo : hi) = mid;
  }
  return lo;
}

}  // namespace

double flipBound(const Mat3& D, const Mat3& E, double limit) {
  // det(D + aE) = det D + a <cof D, E> + a^2 <cof E, D> + a^3 det E.
  const double d0 = D.determinant();
  if (!(d0 > 0.0)) return 0.0;  // already flat or inverted: no step is safe
  const Cubic p{cofactor(D).cwiseProduct(E).sum() / d0, cofactor(E).cwiseProduct(D).sum() / d0,
                E.determinant() / d0};
  // Split [0, limit] at the stationary points of p, where it is monotone, and look for the first
  // sign change. The degenerate cases (c3 = 0, or c3 = c2 = 0 for a tet with three fixed
  // vertices) need nothing special: p' then has fewer roots.
  double stationary[2];
  const int ns = quadraticRoots(3.0 * p.c3, 2.0 * p.c2, p.c1, stationary);
  std::array<double, 4> knots{};
  int nk = 0;
  for (int i = 0; i < ns; ++i)
    if (stationary[i] > 0.0 && stationary[i] < limit) knots[nk++] = stationary[i];
  if (nk == 2 && knots[1] < knots[0]) std::swap(knots[0], knots[1]);  // at most two roots
  knots[nk++] = limit;
  double lo = 0.0;
  for (int i = 0; i < nk; ++i) {
    if (p(knots[i]) <= 0.0) return bisect(p, lo, knots[i]);
    lo = knots[i];
  }
  return limit;
}

double flipBound(const Points& X, const Points& d, const Tets& tets, double limit) {
  double bound = limit;
#pragma omp parallel for reduction(min \
                                   : bound) schedule(static) if (tets.rows() >= kParallelMinimum)
  for (int t = 0; t < static_cast<int>(tets.rows()); ++t)
    bound = std::min(bound, flipBound(edgeMatrix(X, tets, t), edgeMatrix(d, tets, t), limit));
  return bound;
}

}  // namespace tetdeform
