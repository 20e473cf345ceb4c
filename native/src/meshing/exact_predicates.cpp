#include "exact_predicates.h"

#include <array>
#include <cmath>
#include <cstddef>
#include <initializer_list>

namespace tetdeform::meshing {

namespace {

int signOf(double x) { return (x > 0) - (x < 0); }

// s + e == a + b exactly, s the rounded sum (Knuth's branch-free two-sum).
void twoSum(double a, double b, double& s, double& e) {
  s = a + b;
  const double b_part = s - a;
  e = (a - (s - b_part)) + (b - b_part);
}

// a == high + low with each half at most 26 significant bits (Veltkamp's split), so products of
// halves are exact.
void split(double a, double& high, double& low) {
  const double c = 134217729.0 * a;  // 2^27 + 1
  high = c - (c - a);
  low = a - high;
}

// p + e == a * b exactly, p the rounded product (Dekker's product: the exact products of the
// halves recover what rounding p lost; plain arithmetic, so it inlines without FMA hardware).
void twoProduct(double a, double b, double& p, double& e) {
  p = a * b;
  double a_high, a_low, b_high, b_low;
  split(a, a_high, a_low);
  split(b, b_high, b_low);
  e = ((a_high * b_high - p) + a_high * b_low + a_low * b_high) + a_low * b_low;
}

// An exact sum of up to N doubles: nonoverlapping components of increasing magnitude, zeros
// dropped, so the largest component alone gives the sum's sign.
template <std::size_t N>
class Expansion {
 public:
  // Adds x without rounding (grow-expansion: x is two-summed through every component).
  void add(double x) {
    if (x == 0) return;  // common: products of short (float32-made) numbers round nothing
    std::size_t kept = 0;
    for (std::size_t i = 0; i < size_; ++i) {
      double e;
      twoSum(x, parts_[i], x, e);
      if (e != 0) parts_[kept++] = e;
    }
    if (x != 0) parts_[kept++] = x;
    size_ = kept;
  }
  // Adds s * x * y exactly, s = +-1.
  void addProduct(double s, double x, double y) {
    if (x == 0 || y == 0) return;
    double p, e;
    twoProduct(x, y, p, e);
    add(s * p);
    add(s * e);
  }
  int sign() const { return size_ == 0 ? 0 : signOf(parts_[size_ - 1]); }

 private:
  std::array<double, N> parts_{};  // the first size_ hold the components
  std::size_t size_ = 0;
};

// Adds s * det[p; q; r] (rows) to sum exactly: each coordinate of p times its cofactor, a
// difference of two products. Those are exact as two doubles each; when neither rounds (short
// numbers, e.g. differences of float32 coordinates), their difference is two doubles at most.
template <std::size_t N>
void addDet3(Expansion<N>& sum, double s, const Vec3& p, const Vec3& q, const Vec3& r) {
  for (int i = 0; i < 3; ++i) {
    const int j = (i + 1) % 3, k = (i + 2) % 3;
    double x, x_error, y, y_error;
    twoProduct(q(j), r(k), x, x_error);
    twoProduct(q(k), r(j), y, y_error);
    if (x_error == 0 && y_error == 0) {
      double high, low;
      twoSum(x, -y, high, low);
      sum.addProduct(s, p(i), high);
      sum.addProduct(s, p(i), low);
    } else {
      sum.addProduct(s, p(i), x);
      sum.addProduct(s, p(i), x_error);
      sum.addProduct(-s, p(i), y);
      sum.addProduct(-s, p(i), y_error);
    }
  }
}

// Adds s * det[p; q] (rows) to sum exactly.
template <std::size_t N>
void addDet2(Expansion<N>& sum, double s, const Vec2& p, const Vec2& q) {
  sum.addProduct(s, p.x(), q.y());
  sum.addProduct(-s, p.y(), q.x());
}

// b - a when the subtraction rounds nothing (Sterbenz: nearby coordinates); false otherwise.
template <class V>
bool exactDifference(const V& b, const V& a, V& d) {
  for (int k = 0; k < d.size(); ++k) {
    double e;
    twoSum(b(k), -a(k), d(k), e);
    if (e != 0) return false;
  }
  return true;
}

// True when the points agree in one coordinate: they lie in a plane normal to that axis, and the
// determinant has a zero column. Flat parts of modelled surfaces are mostly such planes; this
// spares the expansion there.
bool shareACoordinate(std::initializer_list<const double*> points, int dimension) {
  for (int k = 0; k < dimension; ++k) {
    bool same = true;
    for (const double* p : points) same = same && p[k] == (*points.begin())[k];
    if (same) return true;
  }
  return false;
}

}  // namespace

int exactOrient3dSign(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
  if (shareACoordinate({a.data(), b.data(), c.data(), d.data()}, 3)) return 0;
  Vec3 u, v, w;
  if (exactDifference(b, a, u) && exactDifference(c, a, v) && exactDifference(d, a, w)) {
    Expansion<24> sum;
    addDet3(sum, 1, u, v, w);
    return sum.sign();
  }
  // Multilinearity: det[b-a, c-a, d-a] = det[b, c, d] - det[a, c, d] - det[b, a, d]
  // - det[b, c, a] (the terms with a twice vanish).
  Expansion<96> sum;
  addDet3(sum, 1, b, c, d);
  addDet3(sum, -1, a, c, d);
  addDet3(sum, -1, b, a, d);
  addDet3(sum, -1, b, c, a);
  return sum.sign();
}

int exactOrient2dSign(const Vec2& a, const Vec2& b, const Vec2& c) {
  if (shareACoordinate({a.data(), b.data(), c.data()}, 2)) return 0;
  Vec2 u, v;
  if (exactDifference(b, a, u) && exactDifference(c, a, v)) {
    Expansion<4> sum;
    addDet2(sum, 1, u, v);
    return sum.sign();
  }
  Expansion<12> sum;
  addDet2(sum, 1, b, c);
  addDet2(sum, -1, a, c);
  addDet2(sum, -1, b, a);
  return sum.sign();
}

}  // namespace tetdeform::meshing
