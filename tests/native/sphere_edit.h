// Issue 11, item 15: a UV sphere as Blender makes it, filled by tetrahedralize's defaults, its
// surface vertices below z = -0.9 anchored (as a vertex group holds them: the tets' interior
// vertices stay free) and those above z = 0.9 turned about y around their centroid and moved
// by (0.6, 0, 0.2). Shared by the solver test and the benchmark.
#pragma once
#include <Eigen/Geometry>
#include <cmath>
#include <vector>

#include "meshing_shapes.h"
#include "tetdeform/constraints.h"
#include "tetdeform/tet_mesh.h"
#include "tetdeform/tetrahedralize.h"

namespace tetdeform::test {

struct SphereEdit {
  TetMesh mesh;
  Constraints constraints;
};

inline SphereEdit sphereEdit(int segments, int rings, double degrees) {
  const shapes::Surface s = shapes::uvSphere(segments, rings);
  const TetrahedralizeResult filled = tetrahedralize(s.V, s.F);
  SphereEdit e{TetMesh(filled.vertices, filled.tets), {}};
  std::vector<int> anchors, handle;
  Vec3 centroid = Vec3::Zero();
  for (int v = 0; v < filled.num_surface_vertices; ++v) {
    if (e.mesh.rest()(v, 2) < -0.9) anchors.push_back(v);
    if (e.mesh.rest()(v, 2) > 0.9) {
      handle.push_back(v);
      centroid += e.mesh.rest().row(v).transpose();
    }
  }
  centroid /= static_cast<double>(handle.size());
  const Eigen::Affine3d motion = Eigen::Translation3d(0.6, 0.0, 0.2) *
                                 Eigen::Translation3d(centroid) *
                                 Eigen::AngleAxisd(degrees * M_PI / 180, Vec3::UnitY()) *
                                 Eigen::Translation3d(-centroid);
  e.constraints.addAnchors(anchors, e.mesh.rest());
  e.constraints.addHandleTransform(handle, motion.matrix());
  return e;
}

}  // namespace tetdeform::test
