// The exact flip bound: the largest step keeping det(D + a E) > 0, including degenerate cubics.
#include <gtest/gtest.h>

#include <random>

#include "test_util.h"
#include "tetdeform/flip_bound.h"

using namespace tetdeform;

namespace {

// Reference by dense sampling then bisection: first a in (0, limit] where det <= 0.
double bruteForce(const Mat3& D, const Mat3& E, double limit) {
  const int n = 20000;
  double prev = 0.0;
  for (int i = 1; i <= n; ++i) {
    const double a = limit * i / n;
    if ((D + a * E).determinant() <= 0.0) {
      double lo = prev, hi = a;
      for (int k = 0; k < 100; ++k) {
        const double mid = 0.5 * (lo + hi);
        ((D + mid * E).determinant() > 0.0 ? lo : hi) = mid;
      }
      return lo;
    }
    prev = a;
  }
  return limit;
}

}  // namespace

TEST(FlipBound, MatchesBruteForceOnRandomSteps) {
  std::mt19937 rng(11);
  int limited = 0;
  for (int trial = 0; trial < 500; ++trial) {
    const Mat3 D = test::randomJ(rng, 0.3, 2.0);
    const Mat3 E = Mat3::Random() * 3.0;
    const double a = flipBound(D, E, 1.0);
    const double ref = bruteForce(D, E, 1.0);
    if (ref < 1.0) ++limited;
    EXPECT_NEAR(a, ref, 1e-6) << "trial " << trial;
    EXPECT_GT((D + 0.999999 * a * E).determinant(), 0.0);
  }
  EXPECT_GT(limited, 50);  // the test exercises real bounds, not just "no limit"
}

TEST(FlipBound, LinearCaseOfThreeFixedVertices) {
  // Vertices 0, 1, 2 fixed and vertex 3 moving: E = [0, 0, d3] has rank one, so the cubic and
  // quadratic terms vanish and det(D + aE) is linear in a. Moving vertex 3 through the face
  // (0, 1, 2) flips the tet at a = 0.5.
  const Mat3 D = Mat3::Identity();
  Mat3 E = Mat3::Zero();
  E.col(2) = Vec3(0.3, -0.2, -2.0);
  EXPECT_NEAR(flipBound(D, E, 1.0), 0.5, 1e-12);
  E.col(2) = Vec3(0.3, -0.2, 2.0);  // moving away: no bound
  EXPECT_EQ(flipBound(D, E, 1.0), 1.0);
}

TEST(FlipBound, QuadraticCase) {
  // Two vertices moving: E has rank two, det E = 0, det(D + aE) quadratic.
  const Mat3 D = Mat3::Identity();
  Mat3 E = Mat3::Zero();
  E(0, 0) = -1.0;
  E(1, 1) = -1.0;  // det = (1 - a)^2: touches zero at a = 1 without changing sign
  EXPECT_NEAR(flipBound(D, E, 2.0), 1.0, 1e-6);
  E(1, 1) = -4.0;  // det = (1 - a)(1 - 4a): first root at 0.25
  EXPECT_NEAR(flipBound(D, E, 1.0), 0.25, 1e-12);
}

TEST(FlipBound, ZeroStepAndLimit) {
  EXPECT_EQ(flipBound(Mat3::Identity(), Mat3::Zero(), 1.0), 1.0);
  EXPECT_EQ(flipBound(Mat3::Identity(), -0.1 * Mat3::Identity(), 3.0), 3.0);
  // det = (1 - a)^3, a triple root: rounding hides the last digits, and the bound errs on the
  // safe side.
  const double a = flipBound(Mat3::Identity(), -Mat3::Identity(), 3.0);
  EXPECT_LE(a, 1.0);
  EXPECT_GT(a, 1.0 - 1e-5);
}

TEST(FlipBound, WholeMeshIsTheMinimumOverTets) {
  Points X(5, 3);
  X << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, -1;
  Tets T(2, 4);
  T << 0, 1, 2, 3, 0, 2, 1, 4;
  Points d = Points::Zero(5, 3);
  d(3, 2) = -4.0;  // vertex 3 crosses the base at a = 0.25
  EXPECT_NEAR(flipBound(X, d, T, 1.0), 0.25, 1e-12);
}
