// Internal: an energy's Hessian kept in the SVD frame of J, so that it can be carried to the 12
// vertex coordinates of a tet without ever forming the 9x9 matrix in vec(J).
#pragma once
#include "tetdeform/energy.h"

namespace tetdeform {

// H = (V (x) U) D (V (x) U)^T in vec(J). D is block sparse: entries (0,4,8) x (0,4,8) and the
// pairs (1,3), (2,6), (5,7).
struct SpectralHessian {
  Mat3 U, V;
  Mat9 D;
};

// Psi, dPsi/dJ and the PSD-projected Hessian in the SVD frame. False where Psi is +inf.
bool projectedSpectral(Metric m, const Mat3& J, double& psi, Mat3& P, SpectralHessian& S);

// (L (x) U) D (L (x) U)^T for an R by 3 matrix L: with L = V it is the 9x9 Hessian in vec(J);
// with L = W V, W the 4x3 map of J = X_e W, it is the 12x12 Hessian in the tet's vertices.
template <int R>
Eigen::Matrix<double, 3 * R, 3 * R> sandwich(const SpectralHessian& S,
                                             const Eigen::Matrix<double, R, 3>& L) {
  constexpr int n = 3 * R;
  Eigen::Matrix<double, n, 9> M;  // M(3a + p, 3j + i) = L(a, j) U(p, i)
  for (int a = 0; a < R; ++a)
    for (int j = 0; j < 3; ++j) M.template block<3, 3>(3 * a, 3 * j) = L(a, j) * S.U;
  // Column c of D has its entries at c's partner (pairs) or at 0, 4, 8 (the scaling block).
  constexpr int partner[9] = {-1, 3, 6, 1, -1, 7, 2, 5, -1};
  Eigen::Matrix<double, n, 9> MD;
  for (int c = 0; c < 9; ++c) {
    if (partner[c] < 0)
      MD.col(c) = S.D(0, c) * M.col(0) + S.D(4, c) * M.col(4) + S.D(8, c) * M.col(8);
    else
      MD.col(c) = S.D(c, c) * M.col(c) + S.D(partner[c], c) * M.col(partner[c]);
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
