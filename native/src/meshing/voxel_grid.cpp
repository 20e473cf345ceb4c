#include "voxel_grid.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

#include "geometry.h"

namespace tetdeform::meshing {

namespace {

// Voxels beyond this many are refused rather than exhausting memory.
constexpr double kMaxVoxels = 1 << 24;

}  // namespace

VoxelGrid::VoxelGrid(const Vec3& lo, const Vec3& hi, int resolution, int pad) {
  const Vec3 extent = hi - lo;
  // Coordinates some 1e308 apart overflow the extent; no voxel size can be derived from it.
  if (!extent.allFinite())
    throw std::invalid_argument("cage grid: the points span more than the largest number (" +
                                std::to_string(lo.minCoeff()) + " to " +
                                std::to_string(hi.maxCoeff()) + ")");
  // A hair larger than exact so round-off cannot add a voxel along the longest side; a box of
  // zero size (a single point) gets unit voxels.
  h = extent.maxCoeff() > 0 ? extent.maxCoeff() / resolution * (1 + 1e-9) : 1.0;
  // Counted in double first: huge resolutions or margins must be refused, not overflow.
  double count[3], total = 1;
  for (int k = 0; k < 3; ++k) {
    count[k] = std::max(1.0, std::ceil(extent(k) / h)) + 2.0 * pad;
    total *= count[k];
  }
  if (total > kMaxVoxels) {
    std::ostringstream voxels;
    voxels << total;
    throw std::invalid_argument("cage grid of " + voxels.str() +
                                " voxels is too large (lower the resolution or margin)");
  }
  for (int k = 0; k < 3; ++k) n[k] = static_cast<int>(count[k]);
  const Vec3 size = Vec3(n[0], n[1], n[2]) * h;
  origin = 0.5 * (lo + hi) - 0.5 * size;
  on.assign(static_cast<size_t>(total), 0);
}

std::array<int, 3> VoxelGrid::voxelOf(const Vec3& p) const {
  std::array<int, 3> v;
  // Clamped before the conversion: a far point's voxel number need not fit an int.
  for (int k = 0; k < 3; ++k)
    v[k] = static_cast<int>(std::clamp(std::floor((p(k) - origin(k)) / h), 0.0, n[k] - 1.0));
  return v;
}

TetrahedralizeResult voxelTets(const VoxelGrid& g) {
  const int cx = g.n[0] + 1, cy = g.n[1] + 1, cz = g.n[2] + 1;
  auto corner = [cy, cz](int i, int j, int k) { return (i * cy + j) * cz + k; };
  std::vector<int> id(static_cast<size_t>(cx) * cy * cz, -1);
  int num_vertices = 0;
  const int num_on = static_cast<int>(std::count(g.on.begin(), g.on.end(), 1));

  // Each Kuhn tet walks from corner (0,0,0) to (1,1,1) stepping the axes in one of 6 orders.
  static constexpr int kOrders[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2},
                                        {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
  TetrahedralizeResult r;
  r.tets.resize(6 * num_on, 4);
  int t = 0;
  for (int i = 0; i < g.n[0]; ++i)
    for (int j = 0; j < g.n[1]; ++j)
      for (int k = 0; k < g.n[2]; ++k) {
        if (!g.on[g.index(i, j, k)]) continue;
        for (const auto& order : kOrders) {
          int c[3] = {i, j, k};
          for (int step = 0; step < 4; ++step) {
            if (step > 0) ++c[order[step - 1]];
            int& v = id[corner(c[0], c[1], c[2])];
            if (v < 0) v = num_vertices++;
            r.tets(t, step) = v;
          }
          ++t;
        }
      }

  r.vertices.resize(num_vertices, 3);
  for (int i = 0; i < cx; ++i)
    for (int j = 0; j < cy; ++j)
      for (int k = 0; k < cz; ++k)
        if (const int v = id[corner(i, j, k)]; v >= 0)
          r.vertices.row(v) = g.origin + g.h * Vec3(i, j, k);
  r.num_surface_vertices = 0;
  orientTetsPositively(r.vertices, r.tets);
  return r;
}

}  // namespace tetdeform::meshing
