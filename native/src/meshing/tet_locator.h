// Point location in a tet mesh: the tet containing a point, or for points outside every tet the
// nearest one, with barycentric coordinates from the rest edge matrices.
#pragma once
#include <vector>

#include "box_grid.h"
#include "tet_boundary.h"
#include "tetdeform/tet_mesh.h"
#include "triangle_bvh.h"

namespace tetdeform::meshing {

struct Location {
  int tet = -1;                                    // -1: in no tet
  Eigen::Vector4d bary = Eigen::Vector4d::Zero();  // coordinates of the point in tet
};

// Barycentric coordinates of p in tet t of mesh (they sum to one, negative outside the tet).
Eigen::Vector4d barycentric(const TetMesh& mesh, int t, const Vec3& p);

// Finds containing tets through a uniform grid over the tets' bounding boxes.
class TetLocator {
 public:
  // Indexes the tets of mesh, which must outlive the locator.
  explicit TetLocator(const TetMesh& mesh);

  // A tet containing p (within round-off), or tet -1.
  Location locate(const Vec3& p) const;

 private:
  const TetMesh& mesh_;
  BoxGrid grid_;
};

// Finds the tet nearest to points outside a mesh: the mesh's closest point lies on its boundary,
// so the owner of the nearest boundary triangle is a nearest tet.
class NearestTet {
 public:
  // Indexes the boundary of mesh, which must outlive this.
  explicit NearestTet(const TetMesh& mesh);

  // The nearest tet to p, with p's (extrapolated) coordinates in it.
  Location nearest(const Vec3& p) const;

 private:
  const TetMesh& mesh_;
  std::vector<BoundaryFace> boundary_;
  Triangles faces_;  // #B by 3, the boundary faces as the tree's triangles
  TriangleBvh bvh_;
};

}  // namespace tetdeform::meshing
