// Cages for meshes TetGen cannot take (open, non-manifold, many pieces, huge): a tet mesh around
// the object that is deformed instead, with the object embedded in it (see embedding.h).
#pragma once
#include "tetdeform/tetrahedralize.h"
#include "tetdeform/types.h"

namespace tetdeform {

// The user's own closed low-poly cage cageV (#C by 3), cageF (#G by 3), tetrahedralized.
TetrahedralizeResult userCage(const Points& cageV, const Triangles& cageF,
                              const TetrahedralizeOptions& opt = {});

struct VoxelCageOptions {
  int resolution = 16;  // voxels along the longest bounding-box side
  int margin = 1;       // voxels of dilation around the touched and inside voxels
};

// Voxels touched by surface V (#V by 3), F (#F by 3) plus the inside they enclose, dilated by
// margin, split into conforming tets. Separate parts give separate components.
TetrahedralizeResult voxelCage(const Points& V, const Triangles& F,
                               const VoxelCageOptions& opt = {});

// A grid of resolution cells along the longest side over the bounding box of V (#V by 3),
// grown by padding times the box diagonal on every side.
TetrahedralizeResult boxCage(const Points& V, int resolution = 4, double padding = 0.05);

}  // namespace tetdeform
