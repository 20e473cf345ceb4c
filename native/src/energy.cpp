#include "tetdeform/energy.h"

#include <Eigen/Eigenvalues>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "matrix3.h"
#include "spectral.h"

namespace tetdeform {

Metric metricFromName(const std::string& name) {
  if (name == "lsd") return Metric::LSD;
  if (name == "imr") return Metric::IMR;
  if (name == "arap") return Metric::ARAP;
  if (name == "stretch") return Metric::STRETCH;
  throw std::invalid_argument("unknown metric '" + name + "' (expected lsd, imr, arap or stretch)");
}

const char* metricName(Metric m) {
  switch (m) {
    case Metric::LSD:
      return "lsd";
    case Metric::IMR:
      return "imr";
    case Metric::ARAP:
      return "arap";
    case Metric::STRETCH:
      return "stretch";
  }
  return "?";
}

bool hasBarrier(Metric m, double kappa) {
  return m == Metric::LSD || m == Metric::IMR || kappa > 0.0;
}

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// f(I2, I3) and its first and second partial derivatives.
struct Invariants {
  double f, f2, f3, f22, f23, f33;
};

Invariants& operator+=(Invariants& a, const Invariants& b) {
  a.f += b.f;
  a.f2 += b.f2;
  a.f3 += b.f3;
  a.f22 += b.f22;
  a.f23 += b.f23;
  a.f33 += b.f33;
  return a;
}

// The volume term kappa (log I3)^2 as an f(I3): f3 = 2 kappa log(I3) / I3,
// f33 = 2 kappa (1 - log I3) / I3^2 (negative beyond I3 = e: the projection clamps it).
Invariants volumeTerm(double kappa, double I3) {
  const double l = std::log(I3);
  Invariants r{};
  r.f = kappa * l * l;
  r.f3 = 2.0 * kappa * l / I3;
  r.f33 = 2.0 * kappa * (1.0 - l) / (I3 * I3);
  return r;
}

// LSD = I2/(6 I3) + I2/(6 I3^(1/3))  (the paper's L_s with the factor 1/2, minimum 1);
// IMR = I2 / (3 I3^(2/3)); STRETCH = I2 / 3 (used here only with a volume term); nothing for
// ARAP, which is not an f(I2, I3) (its callers add it). Plus the volume term of stiffness kappa.
// Callers guarantee I3 > kDetEpsilon when kappa > 0 or the metric has a barrier.
Invariants invariants(Metric m, double I2, double I3, double kappa) {
  Invariants r{};
  if (m == Metric::STRETCH) {
    r.f = I2 / 3.0;
    r.f2 = 1.0 / 3.0;
  } else if (m == Metric::LSD) {
    const double a = 1.0 / I3, c = std::cbrt(a);
    const double da = -a * a - c * a / 3.0;                      // d(a + c)/dI3
    const double dda = 2.0 * a * a * a + 4.0 / 9.0 * c * a * a;  // d2(a + c)/dI3^2
    r.f = I2 * (a + c) / 6.0;
    r.f2 = (a + c) / 6.0;
    r.f3 = I2 * da / 6.0;
    r.f23 = da / 6.0;
    r.f33 = I2 * dda / 6.0;
  } else if (m == Metric::IMR) {
    const double p = std::pow(I3, -2.0 / 3.0);
    r.f = I2 * p / 3.0;
    r.f2 = p / 3.0;
    r.f3 = -2.0 / 9.0 * I2 * p / I3;
    r.f23 = -2.0 / 9.0 * p / I3;
    r.f33 = 10.0 / 27.0 * I2 * p / (I3 * I3);
  }
  if (kappa > 0.0) r += volumeTerm(kappa, I3);
  return r;
}

Mat3 skew(const Vec3& v) {
  Mat3 S;
  S << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return S;
}

// d2 det(J) / dvec(J)^2, blocks indexed by columns of J.
Mat9 detHessian(const Mat3& J) {
  Mat9 H = Mat9::Zero();
  H.block<3, 3>(0, 3) = -skew(J.col(2));
  H.block<3, 3>(0, 6) = skew(J.col(1));
  H.block<3, 3>(3, 6) = -skew(J.col(0));
  H.block<3, 3>(3, 0) = H.block<3, 3>(0, 3).transpose();
  H.block<3, 3>(6, 0) = H.block<3, 3>(0, 6).transpose();
  H.block<3, 3>(6, 3) = H.block<3, 3>(3, 6).transpose();
  return H;
}

Vec9 vec(const Mat3& M) { return Eigen::Map<const Vec9>(M.data()); }

// Rotation-variant SVD: J = U diag(s) V^T with U, V proper rotations; s(2) carries the sign of
// det J. V and s^2 come from the closed-form eigensystem of J^T J; U = J V / s, orthonormalised
// largest singular value first. An inexact V inside a near-repeated eigenspace costs nothing:
// U^T U stays I to rounding because the error is scaled by the (small) eigenvalue gap.
void rotationVariantSvd(const Mat3& J, Mat3& U, Vec3& s, Mat3& V) {
  Eigen::SelfAdjointEigenSolver<Mat3> eig;
  eig.computeDirect(J.transpose() * J);
  // Descending order, so the two best-determined directions of U are built first.
  V.col(0) = eig.eigenvectors().col(2);
  V.col(1) = eig.eigenvectors().col(1);
  V.col(2) = V.col(0).cross(V.col(1));
  Vec3 u0 = J * V.col(0), u1 = J * V.col(1);
  const double n0 = u0.norm();
  if (!(n0 > 1e-300)) {  // J = 0: any rotations do
    U.setIdentity();
    V.setIdentity();
    s.setZero();
    return;
  }
  U.col(0) = u0 / n0;
  u1 -= U.col(0).dot(u1) * U.col(0);
  const double n1 = u1.norm();
  U.col(1) = n1 > 1e-300 * n0 ? Vec3(u1 / n1) : U.col(0).unitOrthogonal();
  U.col(2) = U.col(0).cross(U.col(1));
  s = (U.transpose() * J * V).diagonal();
}

// The eigensystem of an isotropic energy's Hessian in vec(J) (Smith, de Goes, Kim 2019):
// three scaling modes from the 3x3 Hessian in the singular values, and per pair (i, j) a twist
// (skew) mode and a flip (symmetric) mode. `clamp` drops negative eigenvalues.
struct Eigensystem {
  Mat3 scaling;      // d2 Psi / ds_i ds_j
  Vec3 twist, flip;  // indexed by the third index k of the pair (i, j)
};

// Leading-minor test: a symmetric 3x3 with positive leading minors needs no clamping.
bool positiveDefinite(const Mat3& A) {
  return A(0, 0) > 0.0 && A(0, 0) * A(1, 1) - A(0, 1) * A(1, 0) > 0.0 && A.determinant() > 0.0;
}

// The eigensystem as the blocks of the frame Hessian D (spectral.h); `clamp` drops negative
// eigenvalues. A pair's 2x2 block has the twist (skew) mode (1, -1)/sqrt 2 and the flip
// (symmetric) mode (1, 1)/sqrt 2 as eigenvectors.
void frameBlocks(const Eigensystem& es, bool clamp, SpectralHessian& S) {
  S.scaling = es.scaling;
  if (clamp && !positiveDefinite(S.scaling)) {
    Eigen::SelfAdjointEigenSolver<Mat3> eig;
    eig.computeDirect(S.scaling);
    S.scaling = eig.eigenvectors() * eig.eigenvalues().cwiseMax(0.0).asDiagonal() *
                eig.eigenvectors().transpose();
  }
  for (int k = 0; k < 3; ++k) {
    const double twist = clamp ? std::max(es.twist(k), 0.0) : es.twist(k);
    const double flip = clamp ? std::max(es.flip(k), 0.0) : es.flip(k);
    S.same(k) = 0.5 * (twist + flip);
    S.cross(k) = 0.5 * (flip - twist);
  }
}

// Eigensystem of f(I2, I3): Psi_i = 2 s_i f2 + f3 s_j s_k, so the twist eigenvalue
// (Psi_i + Psi_j)/(s_i + s_j) = 2 f2 + f3 s_k and the flip one (Psi_i - Psi_j)/(s_i - s_j) =
// 2 f2 - f3 s_k: no division, so equal singular values need no special case.
Eigensystem invariantEigensystem(const Invariants& f, const Vec3& s) {
  Eigensystem es;
  const Vec3 a = 2.0 * s;                               // dI2/ds
  const Vec3 b(s(1) * s(2), s(0) * s(2), s(0) * s(1));  // dI3/ds
  es.scaling = f.f22 * a * a.transpose() + f.f23 * (a * b.transpose() + b * a.transpose()) +
               f.f33 * b * b.transpose();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) es.scaling(i, j) += i == j ? 2.0 * f.f2 : f.f3 * s(3 - i - j);
  for (int k = 0; k < 3; ++k) {
    es.twist(k) = 2.0 * f.f2 + f.f3 * s(k);
    es.flip(k) = 2.0 * f.f2 - f.f3 * s(k);
  }
  return es;
}

// ARAP Psi = sum (s_i - 1)^2: scaling block 2I, flip 2, twist 2 - 4 / (s_i + s_j).
Eigensystem arapEigensystem(const Vec3& s) {
  Eigensystem es;
  es.scaling = 2.0 * Mat3::Identity();
  constexpr int pair[3][2] = {{1, 2}, {0, 2}, {0, 1}};
  for (int k = 0; k < 3; ++k) {
    const double sum = s(pair[k][0]) + s(pair[k][1]);
    es.twist(k) = std::abs(sum) > 1e-12 ? 2.0 - 4.0 / sum : 0.0;
    es.flip(k) = 2.0;
  }
  return es;
}

double arapValue(const Vec3& s) { return (s.array() - 1.0).square().sum(); }

Eigensystem& operator+=(Eigensystem& a, const Eigensystem& b) {
  a.scaling += b.scaling;
  a.twist += b.twist;
  a.flip += b.flip;
  return a;
}

// Gradient and exact Hessian of an f(I2, I3) in vec(J).
Mat3 invariantGradient(const Invariants& f, const Mat3& J) {
  return 2.0 * f.f2 * J + f.f3 * cofactor(J);
}

Mat9 invariantHessian(const Invariants& f, const Mat3& J) {
  const Vec9 g2 = 2.0 * vec(J), g3 = vec(cofactor(J));
  Mat9 H = f.f22 * g2 * g2.transpose() + f.f23 * (g2 * g3.transpose() + g3 * g2.transpose()) +
           f.f33 * g3 * g3.transpose() + f.f3 * detHessian(J);
  H.diagonal().array() += 2.0 * f.f2;
  return H;
}

}  // namespace

double energyValue(Metric m, const Mat3& J, double kappa) {
  if (m == Metric::STRETCH && kappa == 0.0) return J.squaredNorm() / 3.0;
  const double I3 = J.determinant();
  if (hasBarrier(m, kappa) && !(I3 > kDetEpsilon)) return kInf;
  double psi = 0.0;
  if (m == Metric::ARAP) {
    Mat3 U, V;
    Vec3 s;
    rotationVariantSvd(J, U, s, V);
    psi = arapValue(s);
    if (kappa == 0.0) return psi;
  }
  return psi + invariants(m, J.squaredNorm(), I3, kappa).f;
}

bool energyGradient(Metric m, const Mat3& J, double& psi, Mat3& P, double kappa) {
  if (m == Metric::STRETCH && kappa == 0.0) {
    psi = J.squaredNorm() / 3.0;
    P = 2.0 / 3.0 * J;
    return true;
  }
  const double I3 = J.determinant();
  if (hasBarrier(m, kappa) && !(I3 > kDetEpsilon)) return false;
  psi = 0.0;
  P.setZero();
  if (m == Metric::ARAP) {
    Mat3 U, V;
    Vec3 s;
    rotationVariantSvd(J, U, s, V);
    psi = arapValue(s);
    P = 2.0 * (J - U * V.transpose());
    if (kappa == 0.0) return true;
  }
  const Invariants f = invariants(m, J.squaredNorm(), I3, kappa);
  psi += f.f;
  P += invariantGradient(f, J);
  return true;
}

bool energyHessian(Metric m, const Mat3& J, Mat9& H, double kappa) {
  if (m == Metric::STRETCH && kappa == 0.0) {
    H = 2.0 / 3.0 * Mat9::Identity();
    return true;
  }
  const double I3 = J.determinant();
  if (hasBarrier(m, kappa) && !(I3 > kDetEpsilon)) return false;
  H.setZero();
  if (m == Metric::ARAP) {
    Mat3 U, V;
    Vec3 s;
    rotationVariantSvd(J, U, s, V);
    SpectralHessian S{U, V, {}, {}, {}};
    frameBlocks(arapEigensystem(s), false, S);
    H = sandwich(S, V);
    if (kappa == 0.0) return true;
  }
  H += invariantHessian(invariants(m, J.squaredNorm(), I3, kappa), J);
  return true;
}

// The f(I2, I3) part (LSD, IMR, STRETCH and the volume term) and ARAP's singular-value part share
// the eigenvectors, so their eigensystems add: the volume term moves f3 and f33, i.e. the twist
// and flip eigenvalues by +-f3 s_k and the scaling block by f3 s_k off the diagonal and
// f33 (dI3/ds)(dI3/ds)^T; the clamp acts on the sum.
bool projectedSpectral(Metric m, const Mat3& J, double& psi, Mat3& P, SpectralHessian& S,
                       double kappa) {
  if (m == Metric::STRETCH && kappa == 0.0) {
    energyGradient(m, J, psi, P);
    S.U.setIdentity();
    S.V.setIdentity();
    S.scaling = 2.0 / 3.0 * Mat3::Identity();
    S.same.setConstant(2.0 / 3.0);
    S.cross.setZero();
    return true;
  }
  const double I3 = J.determinant();
  if (hasBarrier(m, kappa) && !(I3 > kDetEpsilon)) return false;
  Vec3 s;
  rotationVariantSvd(J, S.U, s, S.V);
  const Invariants f = invariants(m, J.squaredNorm(), I3, kappa);
  psi = f.f;
  P = invariantGradient(f, J);
  Eigensystem es = invariantEigensystem(f, s);
  if (m == Metric::ARAP) {
    psi += arapValue(s);
    P += 2.0 * (J - S.U * S.V.transpose());
    es += arapEigensystem(s);
  }
  frameBlocks(es, true, S);
  return true;
}

bool energyProjected(Metric m, const Mat3& J, double& psi, Mat3& P, Mat9& H, double kappa) {
  SpectralHessian S;
  if (!projectedSpectral(m, J, psi, P, S, kappa)) return false;
  H = sandwich(S, S.V);
  return true;
}

Mat9 clampEigenvalues(const Mat9& H) {
  Eigen::SelfAdjointEigenSolver<Mat9> eig(0.5 * (H + H.transpose()));
  const Vec9 lambda = eig.eigenvalues().cwiseMax(0.0);
  return eig.eigenvectors() * lambda.asDiagonal() * eig.eigenvectors().transpose();
}

}  // namespace tetdeform
