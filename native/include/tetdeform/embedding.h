// Embeds points in a tet cage by barycentric coordinates, so deforming the cage moves them:
// linearly in each cage tet, or smoothly (applySmoothEmbedding).
#pragma once
#include <Eigen/Sparse>
#include <vector>

#include "tetdeform/constraints.h"
#include "tetdeform/tet_mesh.h"
#include "tetdeform/types.h"

namespace tetdeform {

struct Embedding {
  std::vector<int> tet;  // #P containing (or nearest) cage tet of each point
  Eigen::Matrix<double, Eigen::Dynamic, 4, Eigen::RowMajor> bary;  // #P by 4 coordinates
  Tets vertices;    // #P by 4 cage vertices of that tet, the columns the coordinates weigh
  int outside = 0;  // points in no tet, extrapolated from the nearest tet

  // #P by num_cage_vertices sparse matrix W with P = W * cageV.
  Eigen::SparseMatrix<double, Eigen::RowMajor> matrix(int num_cage_vertices) const;
};

// Locates points P (#P by 3) in cage cageV (#C by 3), cageT (#T by 4).
Embedding embed(const Points& cageV, const Tets& cageT, const Points& P);

// Positions (#P by 3) of the embedded points in deformed cage positions cageX (#C by 3).
Points applyEmbedding(const Embedding& e, const Points& cageX);

// The same written into out (#P by 3), e.g. a caller's buffer: no fresh 24 MB per million
// points to fault in on every call.
void applyEmbedding(const Embedding& e, const Points& cageX, Eigen::Ref<Points> out);

// Per cage vertex (#C), the rest-volume-weighted mean of its tets' deformation gradients at
// deformed positions cageX (#C by 3) of cage: the linear part of the vertex's affine map in
// the smooth embedding.
std::vector<Mat3> vertexGradients(const TetMesh& cage, const Points& cageX);

// The smooth embedding: Phong deformation (James 2020, "Phong Deformation: A Better C0
// Interpolant for Embedded Deformation"). Each cage vertex k carries the affine map
// x_k + F_k (p - X_k) (F_k from vertexGradients) and a point p of a tet blends its four
// vertices' maps by its barycentric coordinates b, faded by smoothness s (#C, in [0, 1]):
//   p' = sum_k b_k x_k + (sum_k b_k s_k) sum_k b_k F_k (p - X_k),
// with X the rest of cage (the positions e was embedded in) and p = sum_k b_k X_k. s = 1 is
// Phong deformation, s = 0 the linear embedding. Either way p' is linear in cageX, continuous
// across cage faces and exact for affine motions of the cage (then every F_k is the same and
// the second sum vanishes). At s = 1 the kink at a cage face is, to leading order, the linear
// embedding's with the opposite sign; a blend between cancels most of it. Written into out
// (#P by 3).
void applySmoothEmbedding(const Embedding& e, const TetMesh& cage, const Eigen::VectorXd& smoothness,
                          const Points& cageX, Eigen::Ref<Points> out);

// The embedded points with the given indices as weighted sums of cage vertices.
std::vector<MeshPoint> embeddedPoints(const Embedding& e, const std::vector<int>& indices);

}  // namespace tetdeform
