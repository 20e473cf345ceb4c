// Free-form deformation (Sec. 5.5): a dense bar embedded in a voxel cage, bent through linear
// point constraints on the cage. The dense handle and anchor vertices must land exactly.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <map>

#include "bar_edits.h"
#include "tetdeform/cage.h"
#include "tetdeform/embedding.h"
#include "tetdeform/metrics.h"
#include "tetdeform/solver.h"

using namespace tetdeform;

namespace {

// The boundary triangles of a tet mesh (faces used by one tet).
Triangles boundary(const TetMesh& mesh) {
  std::map<std::array<int, 3>, std::array<int, 3>> faces;
  constexpr int kFace[4][3] = {{1, 2, 3}, {0, 3, 2}, {0, 1, 3}, {0, 2, 1}};
  for (int t = 0; t < mesh.numTets(); ++t)
    for (const auto& f : kFace) {
      std::array<int, 3> tri{mesh.tets()(t, f[0]), mesh.tets()(t, f[1]), mesh.tets()(t, f[2])};
      std::array<int, 3> key = tri;
      std::sort(key.begin(), key.end());
      if (!faces.erase(key)) faces[key] = tri;
    }
  Triangles F(faces.size(), 3);
  int i = 0;
  for (const auto& [key, tri] : faces) F.row(i++) << tri[0], tri[1], tri[2];
  return F;
}

}  // namespace

TEST(Ffd, BendDenseBarThroughVoxelCage) {
  const TetMesh dense = makeBar(8, 8, 32, 1.0, 1.0, 4.0, 6);
  const TetrahedralizeResult cage_mesh = voxelCage(dense.rest(), boundary(dense), {6, 1});
  const TetMesh cage(cage_mesh.vertices, cage_mesh.tets);
  const Embedding e = embed(cage.rest(), cage.tets(), dense.rest());
  EXPECT_EQ(e.outside, 0);

  const Mat4 bend = test::barEdits()[2].transform;
  const std::vector<int> bottom = verticesWhere(dense, 2, 0.0), top = verticesWhere(dense, 2, 4.0);
  Points anchors(bottom.size(), 3), targets(top.size(), 3);
  for (size_t i = 0; i < bottom.size(); ++i) anchors.row(i) = dense.rest().row(bottom[i]);
  for (size_t i = 0; i < top.size(); ++i) {
    const Vec3 r = dense.rest().row(top[i]).transpose();
    targets.row(i) = (bend.topLeftCorner<3, 3>() * r + bend.topRightCorner<3, 1>()).transpose();
  }
  Constraints c;
  c.addPoints(embeddedPoints(e, bottom), anchors);
  c.addPoints(embeddedPoints(e, top), targets);

  const SolveResult r = solve(Objective(cage, Metric::LSD), c, cage.rest());
  EXPECT_EQ(r.status, Status::Converged) << r.message;
  EXPECT_EQ(computeMetrics(cage, r.positions, Metric::LSD).inverted, 0);

  // Handle error measured on the dense vertices, through the embedding.
  const Points moved = applyEmbedding(e, r.positions);
  double err = 0.0;
  for (size_t i = 0; i < top.size(); ++i) err = std::max(err, (moved.row(top[i]) - targets.row(i)).norm());
  for (size_t i = 0; i < bottom.size(); ++i) err = std::max(err, (moved.row(bottom[i]) - anchors.row(i)).norm());
  EXPECT_LE(err, 1e-6 * 4.0);
  // The dense bar follows the bend: its top centre is near the arc's end.
  EXPECT_NEAR(moved.col(2).maxCoeff(), bend(2, 3) + 0.5, 0.6);
}
