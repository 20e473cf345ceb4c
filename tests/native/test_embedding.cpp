// Cages (user, voxel, box) and the barycentric embedding of points in them.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <map>
#include <numeric>
#include <random>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "meshing_shapes.h"
#include "tetdeform/cage.h"
#include "tetdeform/embedding.h"
#include "tetdeform/tet_mesh.h"
#include "tetdeform/tetrahedralize.h"

namespace tetdeform {
namespace {

using shapes::Surface;

// Number of connected components of the tets, joined through shared vertices.
int countComponents(const Tets& T, int num_vertices) {
  std::vector<int> parent(num_vertices);
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (int t = 0; t < T.rows(); ++t)
    for (int k = 1; k < 4; ++k) parent[find(T(t, k))] = find(T(t, 0));
  std::set<int> roots;
  for (int t = 0; t < T.rows(); ++t) roots.insert(find(T(t, 0)));
  return static_cast<int>(roots.size());
}

// Triangles (sorted vertex triples) that belong to exactly one tet.
std::vector<std::array<int, 3>> boundaryFaces(const Tets& T) {
  std::map<std::array<int, 3>, int> count;
  for (int t = 0; t < T.rows(); ++t)
    for (int skip = 0; skip < 4; ++skip) {
      std::array<int, 3> f;
      for (int k = 0, j = 0; k < 4; ++k)
        if (k != skip) f[j++] = T(t, k);
      std::sort(f.begin(), f.end());
      ++count[f];
    }
  std::vector<std::array<int, 3>> faces;
  for (const auto& [f, n] : count) {
    EXPECT_LE(n, 2) << "a triangle is shared by more than two tets";
    if (n == 1) faces.push_back(f);
  }
  return faces;
}

// Checks the cage is a valid tet mesh, conforming (no boundary triangle has cage on both of its
// sides, which mismatched voxel diagonals would cause) and containing every point of P.
void expectValidCage(const TetrahedralizeResult& cage, const Points& P) {
  const TetMesh mesh(cage.vertices, cage.tets);
  EXPECT_EQ(mesh.flippedCount(), 0);
  const auto faces = boundaryFaces(cage.tets);
  Points probes(2 * faces.size(), 3);
  for (size_t i = 0; i < faces.size(); ++i) {
    const Vec3 a = cage.vertices.row(faces[i][0]), b = cage.vertices.row(faces[i][1]),
               c = cage.vertices.row(faces[i][2]);
    const Vec3 center = (a + b + c) / 3, n = (b - a).cross(c - a).normalized();
    const double step = 1e-3 * (b - a).norm();
    probes.row(2 * i) = center + step * n;
    probes.row(2 * i + 1) = center - step * n;
  }
  const Embedding e = embed(cage.vertices, cage.tets, probes);
  EXPECT_EQ(e.outside, static_cast<int>(faces.size()));  // exactly one probe of each pair
  EXPECT_EQ(embed(cage.vertices, cage.tets, P).outside, 0);
}

Points randomPoints(int n, const Vec3& lo, const Vec3& hi, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  Points P(n, 3);
  for (int i = 0; i < n; ++i)
    for (int k = 0; k < 3; ++k) P(i, k) = lo(k) + (hi(k) - lo(k)) * u(rng);
  return P;
}

TEST(VoxelCage, ContainsClosedAndOpenSurfaces) {
  const Surface sphere = shapes::icosphere(3);
  const TetrahedralizeResult cage = voxelCage(sphere.V, sphere.F);
  EXPECT_EQ(cage.num_surface_vertices, 0);
  expectValidCage(cage, sphere.V);
  EXPECT_EQ(countComponents(cage.tets, static_cast<int>(cage.vertices.rows())), 1);
  // The flood fill made it solid: the centre is caged too.
  EXPECT_EQ(embed(cage.vertices, cage.tets, Points::Zero(1, 3)).outside, 0);

  Surface open = shapes::cube();
  open.F.conservativeResize(10, 3);
  expectValidCage(voxelCage(open.V, open.F, {8, 0}), open.V);
}

TEST(VoxelCage, FacesAreCagedNotJustVertices) {
  // One big triangle: its vertices are far apart, its interior must still be inside the cage.
  Surface s;
  s.V.resize(3, 3);
  s.V << 0, 0, 0, 10, 0, 0, 0, 10, 0;
  s.F.resize(1, 3);
  s.F << 0, 1, 2;
  const TetrahedralizeResult cage = voxelCage(s.V, s.F, {20, 0});
  Points on_face(3, 3);
  on_face << 3, 3, 0, 4.9, 5, 0, 1, 8, 0;
  expectValidCage(cage, on_face);
}

TEST(VoxelCage, SeparatePartsGiveSeparateComponents) {
  const Surface two = shapes::merge(shapes::cube(), shapes::cube(Vec3(5, 0, 0), Vec3(6, 1, 1)));
  const TetrahedralizeResult cage = voxelCage(two.V, two.F, {24, 1});
  expectValidCage(cage, two.V);
  EXPECT_EQ(countComponents(cage.tets, static_cast<int>(cage.vertices.rows())), 2);
}

TEST(VoxelCage, LooseVerticesAndBadInput) {
  const Points cloud = randomPoints(50, Vec3::Zero(), Vec3::Ones(), 1);
  expectValidCage(voxelCage(cloud, Triangles(0, 3), {6, 0}), cloud);
  expectValidCage(voxelCage(Points::Ones(1, 3), Triangles(0, 3)), Points::Ones(1, 3));
  EXPECT_THROW(voxelCage(Points(0, 3), Triangles(0, 3)), std::invalid_argument);
  EXPECT_THROW(voxelCage(cloud, Triangles::Constant(1, 3, 50)), std::invalid_argument);
  EXPECT_THROW(voxelCage(cloud, Triangles(0, 3), {0, 1}), std::invalid_argument);
  EXPECT_THROW(voxelCage(cloud, Triangles(0, 3), {8, -1}), std::invalid_argument);
  try {
    voxelCage(cloud, Triangles(0, 3), {100000, 1});
    FAIL() << "huge grid accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_TRUE(std::string(e.what()).find(
                    "voxels is too large (lower the resolution or margin)") != std::string::npos)
        << e.what();
  }
}

// Found by tests/fuzz/fuzz_cage (corpus files cage/extent-overflow-*): points 1e308 apart made
// the extent and the voxel numbers infinite, and converting those to int is undefined.
TEST(VoxelCage, PointsSpanningBeyondTheLargestNumberAreRefused) {
  Points V(2, 3);
  V << -1e308, 0, 0, 1e308, 1, 1;
  for (const auto& build : {std::function<void()>([&] { voxelCage(V, Triangles(0, 3)); }),
                            std::function<void()>([&] { boxCage(V, 4, 0.0); })}) {
    try {
      build();
      ADD_FAILURE() << "an infinite extent was accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("span more than the largest number"), std::string::npos)
          << e.what();
    }
  }
  // Within range but padded beyond it.
  EXPECT_THROW(boxCage(V * 0.5, 4, 1.0), std::invalid_argument);
}

TEST(BoxCage, IsAConformingGrid) {
  const Surface s = shapes::cube(Vec3::Zero(), Vec3(2, 1, 1));
  const TetrahedralizeResult cage = boxCage(s.V, 4, 0.05);
  expectValidCage(cage, s.V);
  // The padded box is 2.24 x 1.24 x 1.24: 4 x 3 x 3 cells of side 0.56.
  EXPECT_EQ(cage.tets.rows(), 6 * 4 * 3 * 3);
  // Two triangles per exposed square of the grid: nothing else is boundary.
  EXPECT_EQ(boundaryFaces(cage.tets).size(), 2u * 2 * (4 * 3 + 3 * 3 + 4 * 3));
  EXPECT_EQ(countComponents(cage.tets, static_cast<int>(cage.vertices.rows())), 1);
  // Padding keeps the points strictly inside.
  const double pad = 0.05 * std::sqrt(6.0);
  EXPECT_LT((cage.vertices.colwise().minCoeff().array() + pad).maxCoeff(), 1e-12);
  EXPECT_GT((cage.vertices.colwise().maxCoeff() - s.V.colwise().maxCoeff()).minCoeff(),
            pad - 1e-12);
}

TEST(BoxCage, FlatInputAndBadParameters) {
  Points flat(4, 3);
  flat << 0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0;
  expectValidCage(boxCage(flat, 3, 0), flat);
  EXPECT_THROW(boxCage(flat, 0), std::invalid_argument);
  EXPECT_THROW(boxCage(flat, 4, -0.1), std::invalid_argument);
  EXPECT_THROW(boxCage(Points(0, 3)), std::invalid_argument);
}

TEST(UserCage, TetrahedralizesTheCageAndNamesIt) {
  const Surface box = shapes::cube(Vec3::Constant(-1.5), Vec3::Constant(1.5));
  const TetrahedralizeResult cage = userCage(box.V, box.F);
  EXPECT_EQ(cage.num_surface_vertices, 8);
  expectValidCage(cage, shapes::icosphere(2).V);

  Surface open = box;
  open.F.conservativeResize(11, 3);
  try {
    userCage(open.V, open.F);
    FAIL() << "open cage accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()),
              "cage: surface is not closed: 3 boundary edges (use a cage for open meshes)");
  }
}

// A cage with uneven tets (TetGen's) and points spread through it.
struct Scene {
  TetrahedralizeResult cage;
  Points P;
};

Scene sphereScene() {
  const Surface s = shapes::icosphere(2);
  TetrahedralizeOptions opt;
  opt.max_volume = 0.01;
  Scene scene{tetrahedralize(s.V, s.F, opt),
              randomPoints(5000, Vec3::Constant(-0.55), Vec3::Constant(0.55), 7)};
  return scene;
}

TEST(Embedding, ReproducesRestPositions) {
  const Scene s = sphereScene();
  const Embedding e = embed(s.cage.vertices, s.cage.tets, s.P);
  EXPECT_EQ(e.outside, 0);
  EXPECT_GE(e.bary.minCoeff(), -1e-12);
  EXPECT_LT((applyEmbedding(e, s.cage.vertices) - s.P).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((e.bary.rowwise().sum().array() - 1).abs().maxCoeff(), 1e-12);
}

TEST(Embedding, ReproducesAffineMaps) {
  const Scene s = sphereScene();
  Points P(s.P.rows() + 1, 3);
  P << s.P, Eigen::RowVector3d(3, 0.2, 0.1);  // an outside point is extrapolated affinely too
  const Embedding e = embed(s.cage.vertices, s.cage.tets, P);
  EXPECT_EQ(e.outside, 1);
  Mat3 A;
  A << 1.2, 0.3, -0.1, 0.05, 0.8, 0.4, -0.2, 0.1, 1.5;
  const Eigen::RowVector3d t(0.3, -2, 5);
  const Points cageX = (s.cage.vertices * A.transpose()).rowwise() + t;
  const Points expected = (P * A.transpose()).rowwise() + t;
  EXPECT_LT((applyEmbedding(e, cageX) - expected).cwiseAbs().maxCoeff(), 1e-12);
}

// The smooth embedding of P in the cage of s at cage positions X, with smoothness s_all.
Points smoothPoints(const Embedding& e, const TetMesh& cage, const Points& X, double s_all = 1.0) {
  Points out(e.bary.rows(), 3);
  applySmoothEmbedding(e, cage, Eigen::VectorXd::Constant(cage.numVertices(), s_all), X, out);
  return out;
}

TEST(SmoothEmbedding, ReproducesAffineMapsAndRest) {
  const Scene s = sphereScene();
  Points P(s.P.rows() + 1, 3);
  P << s.P, Eigen::RowVector3d(3, 0.2, 0.1);  // extrapolated outside the cage
  const Embedding e = embed(s.cage.vertices, s.cage.tets, P);
  const TetMesh cage(s.cage.vertices, s.cage.tets);
  EXPECT_LT((smoothPoints(e, cage, s.cage.vertices) - P).cwiseAbs().maxCoeff(), 1e-12);
  Mat3 A;
  A << 1.2, 0.3, -0.1, 0.05, 0.8, 0.4, -0.2, 0.1, 1.5;
  const Eigen::RowVector3d t(0.3, -2, 5);
  const Points cageX = (s.cage.vertices * A.transpose()).rowwise() + t;
  const Points expected = (P * A.transpose()).rowwise() + t;
  EXPECT_LT((smoothPoints(e, cage, cageX) - expected).cwiseAbs().maxCoeff(), 1e-12);
}

// A smooth bend of the box [-1, 1]^3 about the y axis (x -> angle), the kind a cage is asked
// to carry a surface through.
Points bent(const Points& X) {
  Points Y(X.rows(), 3);
  for (Eigen::Index i = 0; i < X.rows(); ++i) {
    const double r = 2.0 + X(i, 2), a = 0.6 * X(i, 0);
    Y.row(i) << r * std::sin(a), X(i, 1) + 0.1 * X(i, 0) * X(i, 0), r * std::cos(a) - 2.0;
  }
  return Y;
}

TEST(SmoothEmbedding, IsLinearInTheCageAndLinearAtZeroSmoothness) {
  const TetrahedralizeResult grid = boxCage(shapes::cube(Vec3::Constant(-1), Vec3::Ones()).V, 4, 0);
  const TetMesh cage(grid.vertices, grid.tets);
  const Points P = randomPoints(2000, Vec3::Constant(-0.9), Vec3::Constant(0.9), 3);
  const Embedding e = embed(grid.vertices, grid.tets, P);
  const Points X1 = bent(grid.vertices), X2 = grid.vertices.array().square().matrix();
  const Points sum = smoothPoints(e, cage, 0.3 * X1 + 0.7 * X2);
  EXPECT_LT((sum - 0.3 * smoothPoints(e, cage, X1) - 0.7 * smoothPoints(e, cage, X2))
                .cwiseAbs()
                .maxCoeff(),
            1e-12);
  EXPECT_TRUE(smoothPoints(e, cage, X1, 0.0) == applyEmbedding(e, X1));
  Points wrong(P.rows(), 3);
  EXPECT_THROW(applySmoothEmbedding(e, cage, Eigen::VectorXd::Ones(3), X1, wrong),
               std::invalid_argument);
  EXPECT_THROW(vertexGradients(cage, X1.topRows(3)), std::invalid_argument);
}

TEST(SmoothEmbedding, IsContinuousAcrossCageFaces) {
  // A point on a face shared by two tets, embedded in each: the same position either way.
  const TetrahedralizeResult grid = boxCage(shapes::cube(Vec3::Constant(-1), Vec3::Ones()).V, 3, 0);
  const TetMesh cage(grid.vertices, grid.tets);
  std::map<std::array<int, 3>, std::vector<int>> faces;
  for (int t = 0; t < cage.numTets(); ++t)
    for (int k = 0; k < 4; ++k) {
      std::array<int, 3> f;
      for (int j = 0, n = 0; j < 4; ++j)
        if (j != k) f[n++] = cage.tets()(t, j);
      std::sort(f.begin(), f.end());
      faces[f].push_back(t);
    }
  Embedding e;
  int pairs = 0;
  for (const auto& [f, tets] : faces) {
    if (tets.size() != 2) continue;
    for (const int t : tets) {
      Eigen::RowVector4d b = Eigen::RowVector4d::Zero();
      for (int k = 0; k < 4; ++k)
        for (int j = 0; j < 3; ++j)
          if (cage.tets()(t, k) == f[j]) b[k] = (j + 1) / 6.0;  // 1/6, 2/6, 3/6 on the face
      e.tet.push_back(t);
      e.bary.conservativeResize(e.tet.size(), 4);
      e.vertices.conservativeResize(e.tet.size(), 4);
      e.bary.bottomRows(1) = b;
      e.vertices.bottomRows(1) = cage.tets().row(t);
    }
    ++pairs;
  }
  ASSERT_GT(pairs, 100);
  const Points Y = smoothPoints(e, cage, bent(grid.vertices));
  for (int i = 0; i < pairs; ++i)
    EXPECT_LT((Y.row(2 * i) - Y.row(2 * i + 1)).norm(), 1e-12) << "face " << i;
}

TEST(SmoothEmbedding, KinksAtCageFacesAreFarSmaller) {
  // A line through a bent 4^3 grid, sampled finely: the largest turn between consecutive
  // segments is where the line crosses a cage face. Linear interpolation puts the bend there.
  // Phong deformation's kink is as large with the opposite sign (to leading order, where the
  // vertex gradients are exact: the Taylor expansions about the vertices), so the blend of the
  // two cancels most of it (docs/meshing.md).
  const TetrahedralizeResult grid = boxCage(shapes::cube(Vec3::Constant(-1), Vec3::Ones()).V, 4, 0);
  const TetMesh cage(grid.vertices, grid.tets);
  const int n = 2001;
  Points P(n, 3);
  for (int i = 0; i < n; ++i) P.row(i) << -0.95 + 1.9 * i / (n - 1), 0.13, 0.21;
  const Embedding e = embed(grid.vertices, grid.tets, P);
  const Points X = bent(grid.vertices);
  auto largest_turn = [&](const Points& Y) {
    double worst = 0.0;
    for (int i = 1; i + 1 < n; ++i) {
      const Vec3 a = (Y.row(i) - Y.row(i - 1)).transpose(), b = (Y.row(i + 1) - Y.row(i)).transpose();
      worst = std::max(worst, std::atan2(a.cross(b).norm(), a.dot(b)));
    }
    return worst;
  };
  const Points linear = applyEmbedding(e, X);
  const double linear_turn = largest_turn(linear);
  EXPECT_NEAR(largest_turn(smoothPoints(e, cage, X, 1.0)), linear_turn, 0.1 * linear_turn);
  EXPECT_LT(largest_turn(smoothPoints(e, cage, X, 0.6)), 0.25 * linear_turn);
  EXPECT_LT(largest_turn(smoothPoints(e, cage, X, 0.75)), 0.6 * linear_turn);
  // And nearer the bend itself.
  const double linear_error = (linear - bent(P)).cwiseAbs().maxCoeff();
  EXPECT_LT((smoothPoints(e, cage, X, 0.75) - bent(P)).cwiseAbs().maxCoeff(), 0.5 * linear_error);
}

TEST(Embedding, SparseMatrixMatchesApply) {
  const Scene s = sphereScene();
  const Embedding e = embed(s.cage.vertices, s.cage.tets, s.P);
  const int nc = static_cast<int>(s.cage.vertices.rows());
  const Eigen::SparseMatrix<double, Eigen::RowMajor> W = e.matrix(nc);
  EXPECT_EQ(W.rows(), s.P.rows());
  EXPECT_EQ(W.cols(), nc);
  EXPECT_EQ(W.nonZeros(), 4 * s.P.rows());
  const Points X = s.cage.vertices.array() * 1.5 + 0.25;
  EXPECT_LT((Points(W * X) - applyEmbedding(e, X)).cwiseAbs().maxCoeff(), 1e-12);
  Points into = Points::Zero(s.P.rows(), 3);
  applyEmbedding(e, X, into);
  EXPECT_TRUE(into == applyEmbedding(e, X));
  Points wrong(3, 3);
  EXPECT_THROW(applyEmbedding(e, X, wrong), std::invalid_argument);
  EXPECT_THROW(e.matrix(3), std::out_of_range);
  EXPECT_THROW(applyEmbedding(e, s.cage.vertices.topRows(3)), std::out_of_range);
}

TEST(Embedding, OutsidePointsUseTheNearestTet) {
  const TetrahedralizeResult cage = boxCage(shapes::cube().V, 3, 0);
  // Just beyond the x = 1 side, at a generic spot, and far away: the tet used is the one
  // holding the closest cage point.
  Points P(4, 3);
  P << 1.2, 0.37, 0.61, 1, 0.37, 0.61, 40, -30, 0.52, 1, 0, 0.52;
  const Embedding e = embed(cage.vertices, cage.tets, P);
  EXPECT_EQ(e.outside, 2);
  EXPECT_EQ(e.tet[0], e.tet[1]);
  EXPECT_LT(e.bary.row(0).minCoeff(), 0);
  const Points X = applyEmbedding(e, cage.vertices);
  EXPECT_LT((X - P).cwiseAbs().maxCoeff(), 1e-12);  // extrapolation is exact at rest
  // The far point's nearest cage point is the edge point (1, 0, 0.52).
  const Vec3 x3 = cage.vertices.row(cage.tets(e.tet[3], 0));
  const Vec3 x2 = cage.vertices.row(cage.tets(e.tet[2], 0));
  EXPECT_LE((x2 - Vec3(1, 0, 0.52)).norm(), std::sqrt(3.0) / 3 + 1e-12);
  EXPECT_LE((x3 - Vec3(1, 0, 0.52)).norm(), std::sqrt(3.0) / 3 + 1e-12);
}

// Found by tests/fuzz/fuzz_cage (corpus file cage/far-point-overflow): a point so far away
// that every squared distance overflows found no nearest triangle and read boundary face -1.
TEST(Embedding, PointsBeyondSquaredDistanceOverflowStillGetATet) {
  const TetrahedralizeResult cage = boxCage(shapes::cube().V, 2, 0);
  Points P(2, 3);
  P << 3e200, 0.5, 0.5, -1e300, 1e300, 2e-300;
  const Embedding e = embed(cage.vertices, cage.tets, P);
  EXPECT_EQ(e.outside, 2);
  for (const int t : e.tet) {
    EXPECT_GE(t, 0);
    EXPECT_LT(t, cage.tets.rows());
  }
}

TEST(Embedding, NegativelyOrientedCageTetsAreHandled) {
  TetrahedralizeResult cage = boxCage(shapes::cube().V, 2, 0.1);
  for (int t = 0; t < cage.tets.rows(); t += 2) std::swap(cage.tets(t, 0), cage.tets(t, 1));
  const Points P = randomPoints(200, Vec3::Zero(), Vec3::Ones(), 3);
  const Embedding e = embed(cage.vertices, cage.tets, P);
  EXPECT_EQ(e.outside, 0);
  EXPECT_LT((applyEmbedding(e, cage.vertices) - P).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(Embedding, EmbeddedPointsAreCageConstraints) {
  const Scene s = sphereScene();
  const Embedding e = embed(s.cage.vertices, s.cage.tets, s.P);
  const std::vector<int> picked = {0, 17, 4999};
  const std::vector<MeshPoint> points = embeddedPoints(e, picked);
  ASSERT_EQ(points.size(), picked.size());
  const Points X = s.cage.vertices * 2;
  const Points moved = applyEmbedding(e, X);
  for (size_t i = 0; i < picked.size(); ++i) {
    EXPECT_LT((points[i].position(X).transpose() - moved.row(picked[i])).norm(), 1e-12);
    for (int k = 0; k < 4; ++k) EXPECT_GE(points[i].vertex[k], 0);
  }
  EXPECT_THROW(embeddedPoints(e, {5000}), std::out_of_range);
  EXPECT_THROW(embeddedPoints(e, {-1}), std::out_of_range);
}

TEST(Embedding, DegenerateCageAndBadPointsAreRefused) {
  Points V(4, 3);
  V << 0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0;  // flat
  Tets T(1, 4);
  T << 0, 1, 2, 3;
  EXPECT_THROW(embed(V, T, Points::Zero(1, 3)), std::invalid_argument);
  const TetrahedralizeResult cage = boxCage(shapes::cube().V, 2);
  EXPECT_THROW(embed(cage.vertices, cage.tets, Points::Constant(1, 3, NAN)), std::invalid_argument);
}

}  // namespace
}  // namespace tetdeform
