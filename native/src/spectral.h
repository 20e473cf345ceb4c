// Internal: an energy's Hessian kept in the SVD frame of J, so that it can be carried to the 12
// vertex coordinates of a tet without ever forming the 9x9 matrix in vec(J).
#pragma once
#include "tetdeform/energy.h"

namespace tetdeform {

// H = (V (x) U) D (V (x) U)^T in vec(J), with D block sparse and kept as its blocks: `scaling`
// on the diagonal entries (vec indices 0, 4, 8), and for the pair k = (i, j) the 2x2 block on
// vec indices p = 3j + i, q = 3i + j with D(p,p) = D(q,q) = same(k), D(p,q) = cross(k).
struct SpectralHessian {
  Mat3 U, V;
  Mat3 scaling;
  Vec3 same, cross;
};

// Vec indices (p, q) of pair k = (i, j), the pair that leaves out k.
constexpr int kPairIndex[3][2] = {{7, 5}, {6, 2}, {3, 1}};

// Psi, dPsi/dJ and the PSD-projected Hessian in the SVD frame, with the volume term of stiffness
// kappa (energy.h). False where Psi is +inf.
bool projectedSpectral(Metric m, const Mat3& J, double& psi, Mat3& P, SpectralHessian& S,
                       double kappa = 0.0);

// H vec(M) as a 3x3 matrix: M taken to the SVD frame, D applied, and back.
inline Mat3 applySpectral(const SpectralHessian& S, const Mat3& M) {
  const Mat3 X = S.U.transpose() * M * S.V;
  Mat3 Y;
  const Vec3 diagonal = S.scaling * X.diagonal();
  for (int i = 0; i < 3; ++i) Y(i, i) = diagonal(i);
  for (int k = 0; k < 3; ++k) {
    const int p = kPairIndex[k][0], q = kPairIndex[k][1];
    const double xp = X(p % 3, p / 3), xq = X(q % 3, q / 3);
    Y(p % 3, p / 3) = S.same(k) * xp + S.cross(k) * xq;
    Y(q % 3, q / 3) = S.cross(k) * xp + S.same(k) * xq;
  }
  return S.U * Y * S.V.transpose();
}

// w (L (x) U) D (L (x) U)^T for an R by 3 matrix L: with L = V it is the 9x9 Hessian in vec(J);
// with L = W V, W the 4x3 map of J = X_e W, it is the 12x12 Hessian in the tet's vertices.
template <int R>
Eigen::Matrix<double, 3 * R, 3 * R> sandwich(const SpectralHessian& S,
                                             const Eigen::Matrix<double, R, 3>& L, double w = 1.0) {
  constexpr int n = 3 * R;
  Eigen::Matrix<double, n, 9> M;  // M(3a + p, 3j + i) = L(a, j) U(p, i)
  for (int a = 0; a < R; ++a)
    for (int j = 0; j < 3; ++j) M.template block<3, 3>(3 * a, 3 * j) = L(a, j) * S.U;
  Eigen::Matrix<double, n, 9> MD;  // w M D, block by block
  const Mat3 A = w * S.scaling;
  for (int i = 0; i < 3; ++i)
    MD.col(4 * i) = A(0, i) * M.col(0) + A(1, i) * M.col(4) + A(2, i) * M.col(8);
  for (int k = 0; k < 3; ++k) {
    const int p = kPairIndex[k][0], q = kPairIndex[k][1];
    const double a = w * S.same(k), b = w * S.cross(k);
    MD.col(p) = a * M.col(p) + b * M.col(q);
    MD.col(q) = a * M.col(q) + b * M.col(p);
  }
  // H = MD M^T with M^T = (L^T (x) U^T): first the U factor on each 3-column group, then L.
  Eigen::Matrix<double, n, 9> Y;
  for (int j = 0; j < 3; ++j)
    Y.template middleCols<3>(3 * j).noalias() =
        MD.template middleCols<3>(3 * j).lazyProduct(S.U.transpose());
  Eigen::Matrix<double, n, n> H;
  for (int b = 0; b < R; ++b)
    H.template middleCols<3>(3 * b) = L(b, 0) * Y.template middleCols<3>(0) +
                                      L(b, 1) * Y.template middleCols<3>(3) +
                                      L(b, 2) * Y.template middleCols<3>(6);
  return H;
}

}  // namespace tetdeform
