// Internal: small 3x3 helpers shared by the energies and the flip bound.
#pragma once
#include <Eigen/SVD>

#include "tetdeform/types.h"

namespace tetdeform {

// Cofactor matrix of M, d det(M) / dM; columns are cross products of the other two columns.
inline Mat3 cofactor(const Mat3& M) {
  Mat3 C;
  C.col(0) = M.col(1).cross(M.col(2));
  C.col(1) = M.col(2).cross(M.col(0));
  C.col(2) = M.col(0).cross(M.col(1));
  return C;
}

// Polar factors M = R S: R a rotation (det +1), S symmetric; S is positive definite when
// det M > 0 (a mirror in M stays in S as a negative eigenvalue).
inline void polar(const Mat3& M, Mat3& R, Mat3& S) {
  Eigen::JacobiSVD<Mat3> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat3 U = svd.matrixU();
  const Mat3 V = svd.matrixV();
  Vec3 s = svd.singularValues();
  if ((U * V.transpose()).determinant() < 0) {
    U.col(2) *= -1;
    s(2) *= -1;
  }
  R = U * V.transpose();
  S = V * s.asDiagonal() * V.transpose();
}

}  // namespace tetdeform
