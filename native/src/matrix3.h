// Internal: small 3x3 helpers shared by the energies and the flip bound.
#pragma once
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

}  // namespace tetdeform
