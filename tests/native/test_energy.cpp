// Energies: finite-difference checks of every derivative, the analytic projection against a
// numeric eigenvalue clamp, and the invariances the paper claims.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>

#include "../../native/src/assembly.h"
#include "test_util.h"
#include "tetdeform/energy.h"

using namespace tetdeform;

namespace {

const Metric kAll[] = {Metric::LSD, Metric::IMR, Metric::ARAP, Metric::STRETCH};
// Volume stiffnesses the derivative checks run with: the plain metric and one with the
// kappa (log det J)^2 term (stiff enough to dominate LSD's bulk stiffness 1/18).
const double kKappas[] = {0.0, 3.0};

Mat3 perturbed(const Mat3& J, int i, double h) {
  Mat3 K = J;
  K.data()[i] += h;
  return K;
}

}  // namespace

TEST(Energy, GradientMatchesFiniteDifferences) {
  std::mt19937 rng(1);
  for (double k : kKappas)
    for (Metric m : kAll)
      for (int trial = 0; trial < 20; ++trial) {
        const Mat3 J = test::randomJ(rng);
        double psi;
        Mat3 P;
        ASSERT_TRUE(energyGradient(m, J, psi, P, k));
        EXPECT_NEAR(psi, energyValue(m, J, k), 1e-12);
        const double h = 1e-6;
        for (int i = 0; i < 9; ++i) {
          const double fd =
              (energyValue(m, perturbed(J, i, h), k) - energyValue(m, perturbed(J, i, -h), k)) /
              (2 * h);
          EXPECT_NEAR(P.data()[i], fd, 1e-6 * std::max(1.0, std::abs(fd)))
              << metricName(m) << " kappa " << k;
        }
      }
}

TEST(Energy, HessianMatchesFiniteDifferences) {
  std::mt19937 rng(2);
  for (double k : kKappas)
    for (Metric m : kAll)
      for (int trial = 0; trial < 20; ++trial) {
        const Mat3 J = test::randomJ(rng);
        Mat9 H;
        ASSERT_TRUE(energyHessian(m, J, H, k));
        const double h = 1e-6;
        for (int i = 0; i < 9; ++i) {
          double psi;
          Mat3 Pp, Pm;
          energyGradient(m, perturbed(J, i, h), psi, Pp, k);
          energyGradient(m, perturbed(J, i, -h), psi, Pm, k);
          const Mat3 col = (Pp - Pm) / (2 * h);
          for (int j = 0; j < 9; ++j)
            EXPECT_NEAR(H(j, i), col.data()[j], 1e-5 * std::max(1.0, std::abs(H(j, i))))
                << metricName(m) << " kappa " << k << " entry " << j << "," << i;
        }
      }
}

TEST(Energy, AnalyticProjectionEqualsNumericClamp) {
  std::mt19937 rng(3);
  // With the volume term, det J > e (up to 64 here) makes its f33 negative: the scaling block
  // then needs the clamp as well.
  for (double k : kKappas)
    for (Metric m : kAll)
      for (int trial = 0; trial < 50; ++trial) {
        // Stretched tets, where the LSD Hessian is indefinite, and repeated singular values.
        Mat3 J = test::randomJ(rng, 0.2, 4.0);
        if (trial % 10 == 0) J = test::randomRotation(rng) * 1.7;
        if (trial % 10 == 1)  // two equal singular values
          J = test::randomRotation(rng) * Vec3(1.3, 1.3, 0.7).asDiagonal() *
              test::randomRotation(rng);
        if (trial % 10 == 2)  // nearly equal ones
          J = test::randomRotation(rng) * Vec3(2.5, 1.0, 1.0 + 1e-9).asDiagonal() *
              test::randomRotation(rng);
        double psi;
        Mat3 P;
        Mat9 Hp, H;
        ASSERT_TRUE(energyProjected(m, J, psi, P, Hp, k));
        ASSERT_TRUE(energyHessian(m, J, H, k));
        const Mat9 ref = clampEigenvalues(H);
        EXPECT_LE((Hp - ref).norm(), 1e-8 * std::max(1.0, ref.norm()))
            << metricName(m) << " kappa " << k << " trial " << trial;
        EXPECT_GE(Eigen::SelfAdjointEigenSolver<Mat9>(Hp).eigenvalues().minCoeff(),
                  -1e-9 * Hp.norm());
      }
}

TEST(Energy, LsdHessianIsIndefiniteSomewhere) {
  // The projection is not a no-op: a stretched tet has a negative eigenvalue in the exact Hessian.
  Mat9 H;
  ASSERT_TRUE(energyHessian(Metric::LSD, Vec3(3.0, 1.0, 0.5).asDiagonal(), H));
  EXPECT_LT(Eigen::SelfAdjointEigenSolver<Mat9>(H).eigenvalues().minCoeff(), -1e-3);
}

TEST(Energy, InvariantUnderRotations) {
  std::mt19937 rng(4);
  for (Metric m : kAll)
    for (int trial = 0; trial < 20; ++trial) {
      const Mat3 J = test::randomJ(rng);
      const Mat3 R1 = test::randomRotation(rng), R2 = test::randomRotation(rng);
      EXPECT_NEAR(energyValue(m, R1 * J * R2), energyValue(m, J), 1e-10) << metricName(m);
    }
}

TEST(Energy, InvariantUnderTranslationsOfTheTet) {
  // J = A(x) A(e)^-1 sees only edge vectors: translating all four vertices leaves it unchanged.
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1, 1);
  Eigen::Matrix<double, 3, 4> X;
  X << 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1;
  X += 0.2 * Eigen::Matrix<double, 3, 4>::Random();
  const Vec3 shift(u(rng), u(rng), u(rng));
  auto edges = [](const Eigen::Matrix<double, 3, 4>& Y) {
    Mat3 D;
    for (int k = 0; k < 3; ++k) D.col(k) = Y.col(k + 1) - Y.col(0);
    return D;
  };
  const Eigen::Matrix<double, 3, 4> Y = X.colwise() + shift;
  for (Metric m : kAll) EXPECT_NEAR(energyValue(m, edges(X)), energyValue(m, edges(Y)), 1e-12);
}

TEST(Energy, LsdOfScaledRotation) {
  std::mt19937 rng(6);
  for (double s : {0.25, 0.5, 0.9, 1.0, 1.3, 2.0, 5.0}) {
    const Mat3 R = test::randomRotation(rng);
    EXPECT_NEAR(energyValue(Metric::LSD, s * R), 0.5 * (s + 1.0 / s), 1e-12);
  }
  EXPECT_NEAR(energyValue(Metric::LSD, test::randomRotation(rng)), 1.0, 1e-12);
  // Minimum 1 at rotations: any other J costs more.
  for (int trial = 0; trial < 100; ++trial)
    EXPECT_GT(energyValue(Metric::LSD, test::randomJ(rng)), 1.0);
}

TEST(Energy, ImrIsScaleInvariant) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 20; ++trial) {
    const Mat3 J = test::randomJ(rng);
    EXPECT_NEAR(energyValue(Metric::IMR, 3.7 * J), energyValue(Metric::IMR, J), 1e-12);
  }
  EXPECT_NEAR(energyValue(Metric::IMR, 2.0 * test::randomRotation(rng)), 1.0, 1e-12);
}

TEST(Energy, BarriersAreInfiniteOnInvertedTets) {
  const Mat3 flat = Vec3(1.0, 1.0, 0.0).asDiagonal();
  const Mat3 inverted = Vec3(1.0, 1.0, -0.5).asDiagonal();
  for (Metric m : {Metric::LSD, Metric::IMR}) {
    EXPECT_TRUE(std::isinf(energyValue(m, flat)));
    EXPECT_TRUE(std::isinf(energyValue(m, inverted)));
    double psi;
    Mat3 P;
    Mat9 H;
    EXPECT_FALSE(energyGradient(m, inverted, psi, P));
    EXPECT_FALSE(energyProjected(m, inverted, psi, P, H));
  }
  EXPECT_TRUE(std::isfinite(energyValue(Metric::ARAP, inverted)));
}

TEST(Energy, VolumeTermAddsKappaLogDetSquared) {
  std::mt19937 rng(9);
  for (Metric m : kAll)
    for (int trial = 0; trial < 20; ++trial) {
      const Mat3 J = test::randomJ(rng);
      const double l = std::log(J.determinant());
      EXPECT_NEAR(energyValue(m, J, 2.5), energyValue(m, J) + 2.5 * l * l, 1e-12) << metricName(m);
    }
  // Zero at any rotation; equal for a doubling and a halving of the volume.
  EXPECT_NEAR(energyValue(Metric::LSD, test::randomRotation(rng), 4.0), 1.0, 1e-12);
  const Mat3 R = test::randomRotation(rng);
  EXPECT_NEAR(energyValue(Metric::STRETCH, std::cbrt(2.0) * R, 1.0) - std::cbrt(4.0),
              energyValue(Metric::STRETCH, std::cbrt(0.5) * R, 1.0) - std::cbrt(0.25), 1e-12);
  // A barrier for every metric once kappa > 0.
  const Mat3 inverted = Vec3(1.0, 1.0, -0.5).asDiagonal();
  for (Metric m : kAll) {
    EXPECT_TRUE(hasBarrier(m, 1.0));
    EXPECT_TRUE(std::isinf(energyValue(m, inverted, 1.0))) << metricName(m);
    double psi;
    Mat3 P;
    Mat9 H;
    EXPECT_FALSE(energyGradient(m, inverted, psi, P, 1.0));
    EXPECT_FALSE(energyProjected(m, inverted, psi, P, H, 1.0));
    EXPECT_FALSE(energyHessian(m, inverted, H, 1.0));
  }
}

TEST(Energy, VolumeTermRaisesTheBulkStiffness) {
  // Around J = I + e, LSD = 1 + 2/3 |dev e|^2 + 1/18 (tr e)^2 and the volume term adds
  // kappa (tr e)^2: a pure dilation's second derivative grows from 1/9 * 9 to (1/9 + 2 kappa) * 9.
  const double kappa = 2.0, h = 1e-4;
  auto dilation = [&](double t) {
    return energyValue(Metric::LSD, (1.0 + t) * Mat3::Identity(), kappa);
  };
  const double second = (dilation(h) - 2.0 * dilation(0.0) + dilation(-h)) / (h * h);
  EXPECT_NEAR(second, 9.0 * (1.0 / 9.0 + 2.0 * kappa), 1e-4);
}

TEST(Energy, ElementDerivativesMatchFiniteDifferences) {
  // Chain rule through J = A(x) B: the 12-vector gradient and 12x12 Hessian of w Psi.
  std::mt19937 rng(8);
  const Mat3 B = test::randomJ(rng, 0.5, 1.5);
  const double w = 0.37;
  Eigen::Matrix<double, 3, 4> X;
  X << 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1;
  X += 0.1 * Eigen::Matrix<double, 3, 4>::Random();
  auto J = [&](const Eigen::Matrix<double, 3, 4>& Y) {
    Mat3 D;
    for (int k = 0; k < 3; ++k) D.col(k) = Y.col(k + 1) - Y.col(0);
    return Mat3(D * B);
  };
  for (Metric m : kAll) {
    double psi;
    Mat3 P;
    Mat9 HJ;
    ASSERT_TRUE(energyGradient(m, J(X), psi, P));
    ASSERT_TRUE(energyHessian(m, J(X), HJ));
    Eigen::Matrix<double, 3, 4> g;
    Mat12 He;
    elementDerivatives(B, w, P, &HJ, g, &He);
    const double h = 1e-6;
    for (int i = 0; i < 12; ++i) {
      Eigen::Matrix<double, 3, 4> Xp = X, Xm = X;
      Xp.data()[i] += h;
      Xm.data()[i] -= h;
      const double fd = w * (energyValue(m, J(Xp)) - energyValue(m, J(Xm))) / (2 * h);
      EXPECT_NEAR(g.data()[i], fd, 1e-6 * std::max(1.0, std::abs(fd))) << metricName(m);
      double pp, pm;
      Mat3 Pp, Pm;
      energyGradient(m, J(Xp), pp, Pp);
      energyGradient(m, J(Xm), pm, Pm);
      Eigen::Matrix<double, 3, 4> gp, gm;
      elementDerivatives(B, w, Pp, nullptr, gp, nullptr);
      elementDerivatives(B, w, Pm, nullptr, gm, nullptr);
      const Eigen::Matrix<double, 3, 4> col = (gp - gm) / (2 * h);
      for (int j = 0; j < 12; ++j)
        EXPECT_NEAR(He(j, i), col.data()[j], 1e-5 * std::max(1.0, std::abs(He(j, i))))
            << metricName(m);
    }
  }
}

TEST(Energy, MetricNames) {
  for (Metric m : kAll) EXPECT_EQ(metricFromName(metricName(m)), m);
  EXPECT_THROW(metricFromName("mips"), std::invalid_argument);
}
