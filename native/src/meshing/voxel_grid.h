// A dense regular grid of voxels with an on/off flag each, and its conforming tetrahedralization.
#pragma once
#include <array>
#include <vector>

#include "tetdeform/tetrahedralize.h"
#include "tetdeform/types.h"

namespace tetdeform::meshing {

struct VoxelGrid {
  Vec3 origin = Vec3::Zero();  // corner of voxel (0, 0, 0)
  double h = 1;                // voxel side
  std::array<int, 3> n{{0, 0, 0}};
  std::vector<char> on;  // n[0] * n[1] * n[2] flags, x slowest

  // Grid covering box [lo, hi] with `resolution` (>= 1) voxels along its longest side (cubic
  // voxels, other sides rounded up), plus pad (>= 0) voxels on every side, centred on the box.
  // Throws std::invalid_argument when that is more than 2^24 voxels or the box's extent
  // overflows.
  VoxelGrid(const Vec3& lo, const Vec3& hi, int resolution, int pad);

  int index(int i, int j, int k) const { return (i * n[1] + j) * n[2] + k; }
  // Voxel containing p, clamped into the grid.
  std::array<int, 3> voxelOf(const Vec3& p) const;
};

// Six tets per on voxel (Kuhn split: all share the voxel's (0,0,0)-(1,1,1) diagonal, so face
// diagonals agree between neighbours), positively oriented, grid corners shared, unused dropped.
TetrahedralizeResult voxelTets(const VoxelGrid& grid);

}  // namespace tetdeform::meshing
