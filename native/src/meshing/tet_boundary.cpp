#include "tet_boundary.h"

#include <algorithm>

namespace tetdeform::meshing {

std::vector<BoundaryFace> boundaryFaces(const Tets& T) {
  std::vector<BoundaryFace> faces;
  faces.reserve(4 * T.rows());
  for (Eigen::Index t = 0; t < T.rows(); ++t)
    for (int skip = 0; skip < 4; ++skip) {
      BoundaryFace f{{0, 0, 0}, static_cast<int>(t)};
      for (int k = 0, j = 0; k < 4; ++k)
        if (k != skip) f.vertices[j++] = T(t, k);
      std::sort(f.vertices.begin(), f.vertices.end());
      faces.push_back(f);
    }
  std::sort(faces.begin(), faces.end(),
            [](const BoundaryFace& a, const BoundaryFace& b) { return a.vertices < b.vertices; });
  // Keep the faces whose vertex triple occurs once.
  std::vector<BoundaryFace> boundary;
  for (size_t i = 0; i < faces.size();) {
    size_t j = i + 1;
    while (j < faces.size() && faces[j].vertices == faces[i].vertices) ++j;
    if (j - i == 1) boundary.push_back(faces[i]);
    i = j;
  }
  return boundary;
}

Triangles outwardBoundary(const Tets& T) {
  // The face opposite corner k, ordered so that corner k lies on its negative side.
  constexpr int kOpposite[4][3] = {{1, 2, 3}, {0, 3, 2}, {0, 1, 3}, {0, 2, 1}};
  const std::vector<BoundaryFace> faces = boundaryFaces(T);
  Triangles F(faces.size(), 3);
  for (size_t f = 0; f < faces.size(); ++f) {
    const int t = faces[f].tet;
    int k = 0;
    while (std::binary_search(faces[f].vertices.begin(), faces[f].vertices.end(), T(t, k))) ++k;
    for (int j = 0; j < 3; ++j) F(f, j) = T(t, kOpposite[k][j]);
  }
  return F;
}

}  // namespace tetdeform::meshing
