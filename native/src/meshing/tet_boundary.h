// The boundary of a tet mesh: the triangles that belong to a single tet.
#pragma once
#include <array>
#include <vector>

#include "tetdeform/types.h"

namespace tetdeform::meshing {

struct BoundaryFace {
  std::array<int, 3> vertices;  // sorted increasingly
  int tet;                      // the tet it belongs to
};

// Faces of tets T (#T by 4) that no other tet shares.
std::vector<BoundaryFace> boundaryFaces(const Tets& T);

}  // namespace tetdeform::meshing
