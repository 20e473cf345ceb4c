#include "tet_locator.h"

#include <limits>

namespace tetdeform::meshing {

namespace {

// Barycentric coordinates may dip this far below zero for points on a face (round-off).
constexpr double kInsideTolerance = 1e-12;

BoxGrid tetBoxGrid(const TetMesh& mesh) {
  const Points& X = mesh.rest();
  const Tets& T = mesh.tets();
  Points lo(T.rows(), 3), hi(T.rows(), 3);
#pragma omp parallel for
  for (Eigen::Index t = 0; t < T.rows(); ++t) {
    lo.row(t) = X.row(T(t, 0));
    hi.row(t) = X.row(T(t, 0));
    for (int k = 1; k < 4; ++k) {
      lo.row(t) = lo.row(t).cwiseMin(X.row(T(t, k)));
      hi.row(t) = hi.row(t).cwiseMax(X.row(T(t, k)));
    }
  }
  return BoxGrid(lo, hi, BoxGrid::fitCellSize(lo, hi));
}

Triangles triangles(const std::vector<BoundaryFace>& faces) {
  Triangles F(faces.size(), 3);
  for (size_t f = 0; f < faces.size(); ++f)
    F.row(f) << faces[f].vertices[0], faces[f].vertices[1], faces[f].vertices[2];
  return F;
}

}  // namespace

Eigen::Vector4d barycentric(const TetMesh& mesh, int t, const Vec3& p) {
  const Vec3 x0 = mesh.rest().row(mesh.tets()(t, 0));
  const Vec3 b = mesh.restInverse(t) * (p - x0);
  return {1 - b.sum(), b(0), b(1), b(2)};
}

TetLocator::TetLocator(const TetMesh& mesh) : mesh_(mesh), grid_(tetBoxGrid(mesh)) {}

Location TetLocator::locate(const Vec3& p) const {
  Location best;
  double best_min = -std::numeric_limits<double>::infinity();
  const int c = grid_.find(grid_.cellOf(p));
  if (c < 0) return best;
  for (const int* t = grid_.begin(c); t != grid_.end(c); ++t) {
    const Eigen::Vector4d b = barycentric(mesh_, *t, p);
    if (b.minCoeff() > best_min) {
      best_min = b.minCoeff();
      best.tet = *t;
      best.bary = b;
    }
    // Any containing tet will do: on a shared face the neighbours give the same position.
    if (best_min >= 0) break;
  }
  if (best_min < -kInsideTolerance) best.tet = -1;
  return best;
}

NearestTet::NearestTet(const TetMesh& mesh)
    : mesh_(mesh),
      boundary_(boundaryFaces(mesh.tets())),
      faces_(triangles(boundary_)),
      bvh_(mesh.rest(), faces_) {}

Location NearestTet::nearest(const Vec3& p) const {
  Location loc;
  loc.tet = boundary_[bvh_.nearest(p).first].tet;
  loc.bary = barycentric(mesh_, loc.tet, p);
  return loc;
}

}  // namespace tetdeform::meshing
