// Issue 18: a 1 x 1 x 7 bar whose surface is a 4 x 4 x 28 grid of quads split into triangles
// (what bmesh.ops.triangulate makes of a bisected cube), tetrahedralized by TetGen and bound to
// its surface twisted by up to two full turns. TetGen alone puts a dozen interior vertices into
// it, leaving tets with all four vertices on the surface across the bar that a twist turns
// inside out; tetrahedralize()'s interior vertices remove them.
#include <gtest/gtest.h>

#include <map>
#include <tuple>

#include "tetdeform/bar.h"
#include "tetdeform/compatible.h"
#include "tetdeform/metrics.h"
#include "tetdeform/tetrahedralize.h"

using namespace tetdeform;

namespace {

constexpr double kLength = 7.0;

struct Surface {
  Points V;     // #V by 3
  Triangles F;  // #F by 3, facing out
};

// The surface of [0,1] x [0,1] x [0,kLength] as an n x n x m grid of quads, each split along
// one diagonal.
Surface triangulatedBar(int n = 4, int m = 28) {
  std::map<std::tuple<int, int, int>, int> index;
  std::vector<Vec3> V;
  const auto vertex = [&](int i, int j, int k) {
    const auto [it, added] = index.try_emplace({i, j, k}, static_cast<int>(V.size()));
    if (added) V.emplace_back(double(i) / n, double(j) / n, kLength * k / m);
    return it->second;
  };
  std::vector<std::array<int, 3>> F;
  const auto quad = [&](int a, int b, int c, int d) {  // counter-clockwise seen from outside
    F.push_back({a, b, c});
    F.push_back({a, c, d});
  };
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      quad(vertex(i, j, 0), vertex(i, j + 1, 0), vertex(i + 1, j + 1, 0), vertex(i + 1, j, 0));
      quad(vertex(i, j, m), vertex(i + 1, j, m), vertex(i + 1, j + 1, m), vertex(i, j + 1, m));
    }
  for (int i = 0; i < n; ++i)
    for (int k = 0; k < m; ++k) {
      quad(vertex(i, 0, k), vertex(i + 1, 0, k), vertex(i + 1, 0, k + 1), vertex(i, 0, k + 1));
      quad(vertex(i, n, k), vertex(i, n, k + 1), vertex(i + 1, n, k + 1), vertex(i + 1, n, k));
      quad(vertex(0, i, k), vertex(0, i, k + 1), vertex(0, i + 1, k + 1), vertex(0, i + 1, k));
      quad(vertex(n, i, k), vertex(n, i + 1, k), vertex(n, i + 1, k + 1), vertex(n, i, k + 1));
    }
  Surface s{Points(V.size(), 3), Triangles(F.size(), 3)};
  for (size_t v = 0; v < V.size(); ++v) s.V.row(v) = V[v].transpose();
  for (size_t f = 0; f < F.size(); ++f) s.F.row(f) << F[f][0], F[f][1], F[f][2];
  return s;
}

// Tets with all four vertices among the first n.
int tetsOnSurfaceOnly(const Tets& T, int n) {
  int count = 0;
  for (Eigen::Index t = 0; t < T.rows(); ++t) count += (T.row(t).array() < n).all();
  return count;
}

std::vector<int> firstVertices(int n) {
  std::vector<int> v(n);
  for (int i = 0; i < n; ++i) v[i] = i;
  return v;
}

}  // namespace

TEST(TriangulatedBar, InteriorVerticesKeepTheSurfaceAndRemoveTetsSpanningTheBar) {
  const Surface s = triangulatedBar();
  ASSERT_EQ(s.V.rows(), 482);
  TetrahedralizeOptions plain;
  plain.interior_vertices = false;
  const TetrahedralizeResult before = tetrahedralize(s.V, s.F, plain);
  const TetrahedralizeResult after = tetrahedralize(s.V, s.F);
  EXPECT_EQ(after.num_surface_vertices, 482);
  EXPECT_EQ(after.vertices.topRows(482), s.V);  // the object's vertices, unchanged, first
  EXPECT_GT(after.vertices.rows(), before.vertices.rows());
  EXPECT_LT(tetsOnSurfaceOnly(after.tets, 482), tetsOnSurfaceOnly(before.tets, 482));
  EXPECT_EQ(TetMesh(after.vertices, after.tets).flippedCount(), 0);
  std::printf("triangulated bar: TetGen %d vertices (%d interior), %d tets, %d on the surface "
              "only; with interior vertices %d (%d interior), %d tets, %d on the surface only\n",
              int(before.vertices.rows()), int(before.vertices.rows()) - 482,
              int(before.tets.rows()), tetsOnSurfaceOnly(before.tets, 482),
              int(after.vertices.rows()), int(after.vertices.rows()) - 482,
              int(after.tets.rows()), tetsOnSurfaceOnly(after.tets, 482));
}

TEST(TriangulatedBar, WithoutInteriorVerticesTheTwist720IsRefusedNamingHeldTets) {
  const Surface s = triangulatedBar();
  TetrahedralizeOptions plain;
  plain.interior_vertices = false;
  const TetrahedralizeResult t = tetrahedralize(s.V, s.F, plain);
  const TetMesh mesh(t.vertices, t.tets);
  const CompatibleResult r =
      compatibleState(mesh, firstVertices(482), twistAboutVertical(s.V, 720, kLength));
  ASSERT_FALSE(r.ok);
  EXPECT_EQ(r.untangle_stop, UntangleStop::HeldInverted);
  EXPECT_EQ(r.target_problem, TargetProblem::None);  // the twisted surface itself is fine
  ASSERT_FALSE(r.held_inverted.empty());
  for (int tet : r.held_inverted) EXPECT_TRUE((mesh.tets().row(tet).array() < 482).all());
  EXPECT_NE(r.message.find("all four vertices of each are on the surface"), std::string::npos)
      << r.message;
  EXPECT_LT(r.seconds, 0.1);  // found before any untangling
}

class TriangulatedBarTwist : public ::testing::TestWithParam<double> {};

TEST_P(TriangulatedBarTwist, IsFlipFreeWithTheSurfaceExact) {
  const Surface s = triangulatedBar();
  const TetrahedralizeResult t = tetrahedralize(s.V, s.F);
  const TetMesh mesh(t.vertices, t.tets);
  const Points targets = twistAboutVertical(s.V, GetParam(), kLength);
  const CompatibleResult r = compatibleState(mesh, firstVertices(482), targets);
  ASSERT_TRUE(r.ok) << r.message;
  EXPECT_EQ(computeMetrics(mesh, r.positions, Metric::LSD).inverted, 0);
  EXPECT_GT(r.min_det, 0.0);
  EXPECT_EQ((r.positions.topRows(482) - targets).cwiseAbs().maxCoeff(), 0.0);
  std::printf("triangulated bar twist %.0f: %d tets, %d iterations, %.3f s, min det %.3f\n",
              GetParam(), mesh.numTets(), r.iterations, r.seconds, r.min_det);
}

INSTANTIATE_TEST_SUITE_P(Degrees, TriangulatedBarTwist, ::testing::Values(180.0, 360.0, 720.0));
