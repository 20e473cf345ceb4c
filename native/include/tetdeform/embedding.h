// Embeds points in a tet cage by barycentric coordinates, so deforming the cage moves them.
#pragma once
#include <Eigen/Sparse>
#include <vector>

#include "tetdeform/constraints.h"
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

// The embedded points with the given indices as weighted sums of cage vertices.
std::vector<MeshPoint> embeddedPoints(const Embedding& e, const std::vector<int>& indices);

}  // namespace tetdeform
