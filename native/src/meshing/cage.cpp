#include "tetdeform/cage.h"

#include <algorithm>
#include <array>
#include <stdexcept>
#include <string>
#include <vector>

#include "geometry.h"
#include "voxel_grid.h"

namespace tetdeform {

using meshing::VoxelGrid;

namespace {

void checkInput(const Points& V, int resolution, const char* who) {
  const std::string name(who);
  if (V.rows() == 0) throw std::invalid_argument(name + ": no points to enclose");
  if (!V.allFinite()) throw std::invalid_argument(name + ": non-finite point coordinates");
  if (resolution < 1) throw std::invalid_argument(name + ": resolution must be at least 1");
}

// Turns on the voxels holding a vertex (so loose vertices are caged too) and those a face
// touches, by a triangle-box overlap test rather than by the face's vertices alone.
void markSurface(const Points& V, const Triangles& F, VoxelGrid& g) {
  for (Eigen::Index i = 0; i < V.rows(); ++i) {
    const auto v = g.voxelOf(V.row(i));
    g.on[g.index(v[0], v[1], v[2])] = 1;
  }
  const Vec3 half = Vec3::Constant(0.5 * g.h);
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Vec3 a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
    const auto lo = g.voxelOf(a.cwiseMin(b).cwiseMin(c));
    const auto hi = g.voxelOf(a.cwiseMax(b).cwiseMax(c));
    for (int i = lo[0]; i <= hi[0]; ++i)
      for (int j = lo[1]; j <= hi[1]; ++j)
        for (int k = lo[2]; k <= hi[2]; ++k) {
          char& on = g.on[g.index(i, j, k)];
          const Vec3 center = g.origin + g.h * Vec3(i + 0.5, j + 0.5, k + 0.5);
          if (!on && meshing::triangleOverlapsBox(a, b, c, center, half)) on = 1;
        }
  }
}

// Turns on the voxels enclosed by on voxels: flood the outside from the grid border through
// face-adjacent off voxels; what the flood cannot reach is inside.
void fillInside(VoxelGrid& g) {
  std::vector<char> outside(g.on.size(), 0);
  std::vector<std::array<int, 3>> stack;
  auto visit = [&](int i, int j, int k) {
    if (i < 0 || j < 0 || k < 0 || i >= g.n[0] || j >= g.n[1] || k >= g.n[2]) return;
    const int v = g.index(i, j, k);
    if (g.on[v] || outside[v]) return;
    outside[v] = 1;
    stack.push_back({i, j, k});
  };
  for (int i = 0; i < g.n[0]; ++i)
    for (int j = 0; j < g.n[1]; ++j)
      for (int k = 0; k < g.n[2]; ++k)
        if (i == 0 || j == 0 || k == 0 || i == g.n[0] - 1 || j == g.n[1] - 1 || k == g.n[2] - 1)
          visit(i, j, k);
  while (!stack.empty()) {
    const auto [i, j, k] = stack.back();
    stack.pop_back();
    visit(i - 1, j, k), visit(i + 1, j, k), visit(i, j - 1, k);
    visit(i, j + 1, k), visit(i, j, k - 1), visit(i, j, k + 1);
  }
  for (size_t v = 0; v < g.on.size(); ++v) g.on[v] = !outside[v];
}

// Grows the on voxels by `margin` voxels in every direction, including diagonals (a cube of
// side 2 margin + 1 around each), one axis at a time.
void dilate(VoxelGrid& g, int margin) {
  const int stride[3] = {g.n[1] * g.n[2], g.n[2], 1};
  for (int axis = 0; axis < 3; ++axis) {
    const std::vector<char> before = g.on;
    for (int i = 0; i < g.n[0]; ++i)
      for (int j = 0; j < g.n[1]; ++j)
        for (int k = 0; k < g.n[2]; ++k) {
          const int ijk[3] = {i, j, k}, v = g.index(i, j, k);
          if (!before[v]) continue;
          const int lo = std::max(0, ijk[axis] - margin);
          const int hi = std::min(g.n[axis] - 1, ijk[axis] + margin);
          for (int m = lo; m <= hi; ++m) g.on[v + (m - ijk[axis]) * stride[axis]] = 1;
        }
  }
}

}  // namespace

TetrahedralizeResult userCage(const Points& cageV, const Triangles& cageF,
                              const TetrahedralizeOptions& opt) {
  // Say which surface is at fault: the user may be looking at the object, not the cage.
  try {
    return tetrahedralize(cageV, cageF, opt);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("cage: ") + e.what());
  } catch (const std::runtime_error& e) {
    throw std::runtime_error(std::string("cage: ") + e.what());
  }
}

TetrahedralizeResult voxelCage(const Points& V, const Triangles& F, const VoxelCageOptions& opt) {
  checkInput(V, opt.resolution, "voxelCage");
  if (opt.margin < 0) throw std::invalid_argument("voxelCage: margin must not be negative");
  if ((F.array() < 0 || F.array() >= V.rows()).any())
    throw std::invalid_argument("voxelCage: face index out of range");
  // One voxel more than the margin keeps the dilation off the border and lets the outside
  // flood reach around everything.
  VoxelGrid g(V.colwise().minCoeff(), V.colwise().maxCoeff(), opt.resolution, opt.margin + 1);
  markSurface(V, F, g);
  fillInside(g);
  dilate(g, opt.margin);
  return meshing::voxelTets(g);
}

TetrahedralizeResult boxCage(const Points& V, int resolution, double padding) {
  checkInput(V, resolution, "boxCage");
  if (!(padding >= 0)) throw std::invalid_argument("boxCage: padding must not be negative");
  const Vec3 lo = V.colwise().minCoeff(), hi = V.colwise().maxCoeff();
  const Vec3 pad = Vec3::Constant(padding * (hi - lo).norm());
  VoxelGrid g(lo - pad, hi + pad, resolution, 0);
  std::fill(g.on.begin(), g.on.end(), 1);
  return meshing::voxelTets(g);
}

}  // namespace tetdeform
