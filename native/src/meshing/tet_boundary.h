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

// The boundary faces of positively oriented tets T (#T by 4) as triangles (#B by 3) whose
// normals point out of their tets, in the order of boundaryFaces.
Triangles outwardBoundary(const Tets& T);

}  // namespace tetdeform::meshing
