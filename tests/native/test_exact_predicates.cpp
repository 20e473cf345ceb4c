// The exact orientation signs against integer arithmetic, on configurations where the determinant
// cancels to +-1 or 0 from terms near 2^100: double arithmetic gets such signs wrong.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "../../native/src/meshing/exact_predicates.h"

namespace tetdeform::meshing {
namespace {

// Signed integers of any size, just enough for determinants of doubles: sign and magnitude
// (little-endian 32-bit limbs).
struct Big {
  bool negative = false;
  std::vector<std::uint32_t> limbs;

  // x * 2^shift, which must be an integer.
  static Big of(double x, int shift) {
    Big b;
    if (x == 0) return b;
    int exponent;
    const double m = std::frexp(std::abs(x), &exponent);  // |x| = m 2^exponent, m in [0.5, 1)
    auto mantissa = static_cast<std::uint64_t>(std::ldexp(m, 53));
    int bits = exponent - 53 + shift;  // |x| 2^shift = mantissa 2^bits
    for (; bits < 0; ++bits) {
      EXPECT_EQ(mantissa & 1, 0u) << x << " times 2^" << shift << " is no integer";
      mantissa >>= 1;
    }
    b.negative = x < 0;
    b.limbs.assign(bits / 32, 0);
    const int offset = bits % 32;
    const unsigned __int128 wide = static_cast<unsigned __int128>(mantissa) << offset;
    for (int k = 0; k < 3; ++k) b.limbs.push_back(static_cast<std::uint32_t>(wide >> (32 * k)));
    b.trim();
    return b;
  }

  void trim() {
    while (!limbs.empty() && limbs.back() == 0) limbs.pop_back();
    if (limbs.empty()) negative = false;
  }
  int sign() const { return limbs.empty() ? 0 : negative ? -1 : 1; }

  static int compareMagnitude(const Big& a, const Big& b) {
    if (a.limbs.size() != b.limbs.size()) return a.limbs.size() < b.limbs.size() ? -1 : 1;
    for (size_t k = a.limbs.size(); k-- > 0;)
      if (a.limbs[k] != b.limbs[k]) return a.limbs[k] < b.limbs[k] ? -1 : 1;
    return 0;
  }

  friend Big operator*(const Big& a, const Big& b) {
    Big r;
    r.limbs.assign(a.limbs.size() + b.limbs.size() + 1, 0);
    for (size_t i = 0; i < a.limbs.size(); ++i) {
      std::uint64_t carry = 0;
      for (size_t j = 0; j < b.limbs.size(); ++j) {
        const std::uint64_t t =
            static_cast<std::uint64_t>(a.limbs[i]) * b.limbs[j] + r.limbs[i + j] + carry;
        r.limbs[i + j] = static_cast<std::uint32_t>(t);
        carry = t >> 32;
      }
      for (size_t k = i + b.limbs.size(); carry; ++k) {
        const std::uint64_t t = static_cast<std::uint64_t>(r.limbs[k]) + carry;
        r.limbs[k] = static_cast<std::uint32_t>(t);
        carry = t >> 32;
      }
    }
    r.negative = a.negative != b.negative;
    r.trim();
    return r;
  }

  friend Big operator+(const Big& a, const Big& b) {
    Big r;
    if (a.negative == b.negative) {  // magnitudes add
      r.negative = a.negative;
      std::uint64_t carry = 0;
      for (size_t k = 0; k < std::max(a.limbs.size(), b.limbs.size()) || carry; ++k) {
        const std::uint64_t t =
            carry + (k < a.limbs.size() ? a.limbs[k] : 0) + (k < b.limbs.size() ? b.limbs[k] : 0);
        r.limbs.push_back(static_cast<std::uint32_t>(t));
        carry = t >> 32;
      }
    } else {  // the larger magnitude minus the smaller, with its sign
      const bool a_larger = compareMagnitude(a, b) >= 0;
      const Big &big = a_larger ? a : b, &small = a_larger ? b : a;
      r.negative = big.negative;
      std::int64_t borrow = 0;
      for (size_t k = 0; k < big.limbs.size(); ++k) {
        std::int64_t t = static_cast<std::int64_t>(big.limbs[k]) - borrow -
                         (k < small.limbs.size() ? small.limbs[k] : 0);
        borrow = t < 0;
        if (t < 0) t += std::int64_t{1} << 32;
        r.limbs.push_back(static_cast<std::uint32_t>(t));
      }
    }
    r.trim();
    return r;
  }
  Big operator-() const {
    Big r = *this;
    r.negative = !negative;
    r.trim();
    return r;
  }
  friend Big operator-(const Big& a, const Big& b) { return a + -b; }
};

// The exact sign of det[b-a, c-a, d-a] with every coordinate times 2^shift an integer.
int referenceOrient3d(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d, int shift) {
  Big u[3], v[3], w[3];
  for (int k = 0; k < 3; ++k) {
    const Big ak = Big::of(a(k), shift);
    u[k] = Big::of(b(k), shift) - ak;
    v[k] = Big::of(c(k), shift) - ak;
    w[k] = Big::of(d(k), shift) - ak;
  }
  return (u[0] * (v[1] * w[2] - v[2] * w[1]) + u[1] * (v[2] * w[0] - v[0] * w[2]) +
          u[2] * (v[0] * w[1] - v[1] * w[0]))
      .sign();
}

int referenceOrient2d(const Vec2& a, const Vec2& b, const Vec2& c, int shift) {
  Big u[2], v[2];
  for (int k = 0; k < 2; ++k) {
    const Big ak = Big::of(a(k), shift);
    u[k] = Big::of(b(k), shift) - ak;
    v[k] = Big::of(c(k), shift) - ak;
  }
  return (u[0] * v[1] - u[1] * v[0]).sign();
}

// An integer matrix of determinant 1 with entries near 2^bits: shears of the identity.
Eigen::Matrix3d unimodular(std::mt19937& rng, int bits) {
  Eigen::Matrix3d M = Eigen::Matrix3d::Identity();
  std::uniform_int_distribution<int> row(0, 2), factor(-3, 3);
  while (M.cwiseAbs().maxCoeff() < std::ldexp(1.0, bits)) {
    const int i = row(rng), j = (i + 1 + row(rng) % 2) % 3;
    M.row(i) += factor(rng) * M.row(j);
  }
  return M;
}

int plainSign(double x) { return (x > 0) - (x < 0); }

TEST(ExactPredicates, Orient3dIsExactWhereDoublesCancel) {
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> offset(-(1 << 30), 1 << 30), power(-80, 80);
  int double_wrong = 0, cases = 0;
  for (int trial = 0; trial < 400; ++trial) {
    const Eigen::Matrix3d M = unimodular(rng, 33);  // rows: b - a, c - a, d - a; det 1
    const Vec3 a(offset(rng), offset(rng), offset(rng));
    const int p = power(rng);  // exact scaling: the sign stays
    auto at = [p](const Vec3& x) -> Vec3 { return x * std::ldexp(1.0, p); };
    const Vec3 b = a + M.row(0).transpose(), c = a + M.row(1).transpose(),
               d = a + M.row(2).transpose(), flat = a + (M.row(0) + M.row(1)).transpose();
    for (const auto& [points, expected] : {std::make_pair(std::array<Vec3, 4>{a, b, c, d}, 1),
                                           std::make_pair(std::array<Vec3, 4>{a, c, b, d}, -1),
                                           std::make_pair(std::array<Vec3, 4>{a, b, c, flat}, 0)}) {
      const Vec3 A = at(points[0]), B = at(points[1]), C = at(points[2]), D = at(points[3]);
      ASSERT_EQ(referenceOrient3d(A, B, C, D, 200), expected);
      EXPECT_EQ(orient3dSign(A, B, C, D), expected) << "trial " << trial;
      // Every even permutation keeps the sign, an odd one flips it.
      EXPECT_EQ(orient3dSign(B, C, A, D), expected);
      EXPECT_EQ(orient3dSign(D, C, B, A), expected);
      EXPECT_EQ(orient3dSign(B, A, C, D), -expected);
      double_wrong += plainSign((B - A).cross(C - A).dot(D - A)) != expected;
      ++cases;
    }
  }
  // The configurations are hard: plain doubles miss many of these signs.
  EXPECT_GT(double_wrong, cases / 4);
}

TEST(ExactPredicates, Orient3dIsExactWhenDifferencesRound) {
  // A tiny point a near the plane through b, c and d = b + c, which holds the origin: b - a and
  // the like need some 90 bits, and det is 2^-70 of its terms, so the expansion of
  // det[b, c, d] - det[a, c, d] - ... decides. Checked against integers.
  std::mt19937 rng(11);
  std::uniform_int_distribution<int> small(-1000, 1000), tiny(-(1 << 20), 1 << 20);
  int nonzero = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const Eigen::Matrix3d M = unimodular(rng, 20);
    const Vec3 a = Vec3(tiny(rng), tiny(rng), tiny(rng)) * std::ldexp(1.0, -70);
    const Vec3 base(small(rng), small(rng), small(rng));
    const Vec3 b = base + M.row(0).transpose(), c = base + M.row(1).transpose(), d = b + c;
    const int expected = referenceOrient3d(a, b, c, d, 70);
    EXPECT_EQ(orient3dSign(a, b, c, d), expected) << "trial " << trial;
    nonzero += expected != 0;
    // b, c and their midpoint are collinear: zero whatever the fourth point.
    const Vec3 e = b + (c - b) * 0.5;
    EXPECT_EQ(orient3dSign(b, c, e, a), 0);
  }
  EXPECT_GT(nonzero, 250);
}

TEST(ExactPredicates, Orient2dIsExactWhereDoublesCancel) {
  std::mt19937 rng(5);
  std::uniform_int_distribution<int> offset(-(1 << 30), 1 << 30), power(-80, 80);
  std::uniform_int_distribution<int> factor(-3, 3);
  int double_wrong = 0;
  for (int trial = 0; trial < 400; ++trial) {
    Eigen::Matrix2d M = Eigen::Matrix2d::Identity();  // det 1, entries near 2^50
    for (int i = 0; M.cwiseAbs().maxCoeff() < std::ldexp(1.0, 50); ++i) {
      const int f = factor(rng) == 0 ? 1 : factor(rng);
      M.row(i % 2) += f * M.row(1 - i % 2);
    }
    const double scale = std::ldexp(1.0, power(rng));
    const Vec2 a = Vec2(offset(rng), offset(rng)) * scale;
    const Vec2 b = a + M.row(0).transpose() * scale, c = a + M.row(1).transpose() * scale;
    ASSERT_EQ(referenceOrient2d(a, b, c, 200), 1);
    EXPECT_EQ(orient2dSign(a, b, c), 1) << "trial " << trial;
    EXPECT_EQ(orient2dSign(a, c, b), -1);
    EXPECT_EQ(orient2dSign(a, b, a + (b - a) * 0.5), 0);
    double_wrong += plainSign((b - a).x() * (c - a).y() - (b - a).y() * (c - a).x()) != 1;
  }
  EXPECT_GT(double_wrong, 0);
}

}  // namespace
}  // namespace tetdeform::meshing
