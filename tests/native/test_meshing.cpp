// Surface checks, welding and TetGen tetrahedralization: what is accepted, and the exact
// refusal for each kind of bad surface.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <stdexcept>
#include <string>
#include <tuple>
#include <vector>

#include "meshing_shapes.h"
#include "tetdeform/surface_check.h"
#include "tetdeform/tet_mesh.h"
#include "tetdeform/tetrahedralize.h"

namespace tetdeform {
namespace {

using shapes::Surface;

// Asserts the result keeps the input vertices in front, in order, and is a valid positive mesh
// filling the surface's volume.
void expectFills(const Surface& s, const TetrahedralizeResult& r) {
  ASSERT_GE(r.vertices.rows(), s.V.rows());
  EXPECT_EQ(r.num_surface_vertices, s.V.rows());
  EXPECT_TRUE(r.vertices.topRows(s.V.rows()) == s.V);
  const TetMesh mesh(r.vertices, r.tets);
  EXPECT_EQ(mesh.flippedCount(), 0);
  for (int t = 0; t < mesh.numTets(); ++t) EXPECT_GT(mesh.restVolume(t), 0);
  EXPECT_NEAR(mesh.totalRestVolume(), shapes::enclosedVolume(s), 1e-12);
}

// The message tetrahedralize() refuses the surface with.
std::string refusal(const Surface& s) {
  try {
    tetrahedralize(s.V, s.F);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  ADD_FAILURE() << "surface was accepted";
  return "";
}

bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

TEST(Tetrahedralize, CubeKeepsInputVertices) {
  const Surface s = shapes::cube();
  EXPECT_TRUE(checkSurface(s.V, s.F).ok());
  expectFills(s, tetrahedralize(s.V, s.F));
}

TEST(Tetrahedralize, IcosphereKeepsInputVertices) {
  const Surface s = shapes::icosphere(3);
  const TetrahedralizeResult r = tetrahedralize(s.V, s.F);
  expectFills(s, r);
  EXPECT_GT(r.vertices.rows(), s.V.rows());  // quality refinement adds interior points
}

TEST(Tetrahedralize, TorusKeepsInputVertices) {
  const Surface s = shapes::torus(1.0, 0.3, 32, 16);
  expectFills(s, tetrahedralize(s.V, s.F));
}

TEST(Tetrahedralize, VolumeBoundsAreHonoured) {
  const Surface s = shapes::icosphere(2);
  TetrahedralizeOptions opt;
  opt.max_volume = 0.01;
  const TetrahedralizeResult r = tetrahedralize(s.V, s.F, opt);
  expectFills(s, r);
  const TetMesh mesh(r.vertices, r.tets);
  for (int t = 0; t < mesh.numTets(); ++t) EXPECT_LE(mesh.restVolume(t), opt.max_volume);

  opt.max_volume = 0;
  opt.max_relative_volume = 1e-3;  // of the 2 x 2 x 2 bounding box
  const TetrahedralizeResult bounded = tetrahedralize(s.V, s.F, opt);
  const TetMesh relative(bounded.vertices, bounded.tets);
  for (int t = 0; t < relative.numTets(); ++t) EXPECT_LE(relative.restVolume(t), 8e-3);
}

TEST(Tetrahedralize, WithoutQualityOrSurfacePreservation) {
  const Surface s = shapes::icosphere(2);
  TetrahedralizeOptions opt;
  opt.quality = 0;
  const TetrahedralizeResult plain = tetrahedralize(s.V, s.F, opt);
  expectFills(s, plain);
  EXPECT_EQ(plain.vertices.rows(), s.V.rows());  // nothing asks for extra points
  opt.preserve_surface = false;
  opt.quality = 2;
  expectFills(s, tetrahedralize(s.V, s.F, opt));
}

TEST(Tetrahedralize, LooseVertexInsideBecomesInteriorVertex) {
  Surface s = shapes::cube();
  s.V.conservativeResize(9, 3);
  s.V.row(8) << 0.5, 0.4, 0.3;
  expectFills(s, tetrahedralize(s.V, s.F));
}

TEST(Tetrahedralize, LooseVertexOutsideIsRefused) {
  Surface s = shapes::cube();
  s.V.conservativeResize(9, 3);
  s.V.row(8) << 5, 5, 5;
  EXPECT_EQ(refusal(s),
            "tetrahedralize: vertices outside the closed surface: 1 (delete loose vertices first)");
}

TEST(Tetrahedralize, BadOptionsAreRefused) {
  const Surface s = shapes::cube();
  TetrahedralizeOptions opt;
  opt.quality = 0.5;
  EXPECT_THROW(tetrahedralize(s.V, s.F, opt), std::invalid_argument);
  opt = {};
  opt.max_volume = -1;
  EXPECT_THROW(tetrahedralize(s.V, s.F, opt), std::invalid_argument);
  opt = {};
  opt.max_relative_volume = 1e-9;  // a billion tets
  try {
    tetrahedralize(s.V, s.F, opt);
    FAIL() << "tiny volume bound accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_TRUE(contains(e.what(), "the volume bound is too small")) << e.what();
  }
}

TEST(SurfaceCheck, OpenMeshReportsBoundaryEdges) {
  Surface s = shapes::cube();
  s.F.conservativeResize(11, 3);  // drop one triangle of the x = hi side
  const SurfaceReport r = checkSurface(s.V, s.F);
  EXPECT_EQ(r.boundary_edges, 3);
  EXPECT_FALSE(r.closedManifold());
  EXPECT_EQ(r.message(), "surface is not closed: 3 boundary edges (use a cage for open meshes)");
  EXPECT_EQ(refusal(s), r.message());
}

// Found by tests/fuzz/fuzz_tetrahedralize (corpus file tetrahedralize/extent-overflow-1): a
// surface spanning more than a double holds made the check's grid divide inf by inf and
// convert the NaN to an integer (undefined; UBSan in scripts/test-sanitizers.sh sees it).
TEST(SurfaceCheck, SurfacesSpanningBeyondTheLargestNumberAreChecked) {
  Points V(4, 3);
  V << -1e308, 0, 0, 1e308, 0, 0, 0, 1e308, 0, 0, 0, 1e308;
  Triangles F(4, 3);
  F << 0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3;
  const SurfaceReport r = checkSurface(V, F);
  EXPECT_TRUE(r.closedManifold()) << r.message();
  EXPECT_EQ(r.self_intersections, 0);
  EXPECT_EQ(r.nonfinite_vertices, 0);
}

TEST(SurfaceCheck, ThreeFacesOnAnEdgeAreNonManifold) {
  Surface s = shapes::cube();
  s.V.conservativeResize(9, 3);
  s.V.row(8) << 0.5, -1, -1;  // a fin hanging off the edge between vertices 0 and 1
  s.F.conservativeResize(13, 3);
  s.F.row(12) << 0, 1, 8;
  const SurfaceReport r = checkSurface(s.V, s.F);
  EXPECT_EQ(r.nonmanifold_edges, 1);
  EXPECT_EQ(r.boundary_edges, 2);
  EXPECT_TRUE(contains(r.message(), "1 non-manifold edge (shared by three or more faces)"));
  EXPECT_EQ(refusal(s), r.message());
}

TEST(SurfaceCheck, CubesTouchingAtAVertexAreNonManifold) {
  Surface s = shapes::merge(shapes::cube(), shapes::cube(Vec3::Ones(), Vec3::Constant(2)));
  // Make the second cube use the first cube's corner (1, 1, 1) = vertex 7; its own copy, vertex
  // 8, is left unused (far away, so it is no duplicate).
  for (int i = 0; i < s.F.size(); ++i)
    if (s.F.data()[i] == 8) s.F.data()[i] = 7;
  s.V.row(8) << 5, 5, 5;
  const SurfaceReport r = checkSurface(s.V, s.F);
  EXPECT_EQ(r.nonmanifold_vertices, 1);
  EXPECT_EQ(r.boundary_edges, 0);
  EXPECT_EQ(r.nonmanifold_edges, 0);
  EXPECT_EQ(r.message(), "1 non-manifold vertex (pieces touching at a single vertex)");
  EXPECT_EQ(refusal(s), r.message());
}

// Issue 26, item 14: a second face on the same three vertices was reported as non-manifold
// edges and a face intersecting itself ("the triangles through vertices 0 1 3 and 0 1 3").
TEST(SurfaceCheck, DuplicateFacesAreReportedAsSuch) {
  Surface s = shapes::cube();
  s.F.conservativeResize(14, 3);
  s.F.row(12) = s.F.row(3);
  s.F.row(13) << s.F(5, 0), s.F(5, 2), s.F(5, 1);  // the other orientation
  const SurfaceReport r = checkSurface(s.V, s.F);
  EXPECT_EQ(r.duplicate_faces, 2);
  EXPECT_EQ(r.nonmanifold_edges, 0);
  EXPECT_EQ(r.boundary_edges, 0);
  EXPECT_EQ(r.self_intersections, 0);
  EXPECT_FALSE(r.ok());
  const std::string first = std::to_string(s.F(3, 0)) + " " + std::to_string(s.F(3, 1)) + " " +
                            std::to_string(s.F(3, 2));
  EXPECT_EQ(r.message(), "2 duplicate faces (on the same vertices as another face, first: "
                         "vertices " + first + "; delete them)");
  EXPECT_EQ(refusal(s), r.message());
}

TEST(SurfaceCheck, DegenerateFacesAreReported) {
  Surface s = shapes::cube();
  s.F.conservativeResize(13, 3);
  s.F.row(12) << 0, 0, 1;  // repeated index
  EXPECT_EQ(checkSurface(s.V, s.F).degenerate_faces, 1);

  s = shapes::cube();
  s.V.conservativeResize(9, 3);
  s.V.row(8) << 0.5, 0, 0;  // on the edge from vertex 0 to 1: a zero-area face
  s.F.conservativeResize(13, 3);
  s.F.row(12) << 0, 8, 1;
  const SurfaceReport r = checkSurface(s.V, s.F);
  EXPECT_EQ(r.degenerate_faces, 1);
  EXPECT_TRUE(contains(r.message(), "1 degenerate face (zero area or a repeated vertex)"));
  EXPECT_EQ(refusal(s), r.message());
}

TEST(SurfaceCheck, DuplicateVerticesAreReportedAndWelded) {
  Surface s = shapes::cube();
  s.V.conservativeResize(9, 3);
  s.V.row(8) = s.V.row(0);
  for (int f = 0; f < 4; ++f)
    for (int k = 0; k < 3; ++k)
      if (s.F(f, k) == 0) s.F(f, k) = 8;  // the z = lo and y = lo sides use the copy
  const SurfaceReport r = checkSurface(s.V, s.F);
  EXPECT_EQ(r.duplicate_vertices, 1);
  EXPECT_EQ(r.self_intersections, 0);  // faces meeting at the copy do share a vertex
  EXPECT_TRUE(contains(r.message(), "1 duplicate vertex (weld them first)"));
  EXPECT_EQ(refusal(s), r.message());

  const Welded w = weldVertices(s.V, s.F, 0);
  EXPECT_EQ(w.V.rows(), 8);
  EXPECT_EQ(w.F.rows(), 12);
  EXPECT_EQ(w.map[8], w.map[0]);
  EXPECT_TRUE(checkSurface(w.V, w.F).ok());
}

TEST(SurfaceCheck, WeldToleranceCountsNearDuplicates) {
  Surface s = shapes::cube();
  s.V.conservativeResize(10, 3);
  s.V.row(8) = s.V.row(0) + Eigen::RowVector3d(1e-10, 0, 0);
  s.V.row(9) = s.V.row(1) + Eigen::RowVector3d(0, 0, -2e-10);
  s.F(0, 0) = 8;  // (0, 2, 3) -> (8, 2, 3)
  s.F(1, 2) = 9;  // (0, 3, 1) -> (0, 3, 9)
  EXPECT_EQ(checkSurface(s.V, s.F, 0).duplicate_vertices, 0);
  const SurfaceReport r = checkSurface(s.V, s.F, 1e-9);
  EXPECT_EQ(r.duplicate_vertices, 2);
  EXPECT_TRUE(contains(r.message(), "2 duplicate vertices within 1e-09 (weld them first)"));

  const Welded w = weldVertices(s.V, s.F, 1e-9);
  EXPECT_EQ(w.V.rows(), 8);
  EXPECT_TRUE(w.V == shapes::cube().V);  // first occurrences are kept, in order
  EXPECT_TRUE(checkSurface(w.V, w.F).ok());
  expectFills({w.V, w.F}, tetrahedralize(w.V, w.F));
}

TEST(SurfaceCheck, InterpenetratingCubesSelfIntersect) {
  const Surface s =
      shapes::merge(shapes::cube(), shapes::cube(Vec3::Constant(0.5), Vec3::Constant(1.5)));
  const SurfaceReport r = checkSurface(s.V, s.F);
  EXPECT_TRUE(r.closedManifold());
  // The first pair: the first cube's top (face 2, z = 1) and the second cube's y = 0.5 side.
  ASSERT_EQ(r.self_intersections, 18);
  EXPECT_EQ(r.message(),
            "18 pairs of self-intersecting faces (first: the triangles through vertices 4 5 7 "
            "and 8 9 13)");
  EXPECT_EQ(r.intersecting_faces.front(), (std::array<int, 2>{2, 16}));
  EXPECT_EQ(refusal(s), r.message());
  EXPECT_EQ(checkSurface(s.V, s.F, 0, false).self_intersections, 0);
}

TEST(SurfaceCheck, CoplanarOverlapAndTouchingCount) {
  // A second cube sharing part of the first's top side, without sharing vertices.
  const Surface touching =
      shapes::merge(shapes::cube(), shapes::cube(Vec3(0.2, 0.2, 1), Vec3(0.8, 0.8, 2)));
  EXPECT_GT(checkSurface(touching.V, touching.F).self_intersections, 0);
  const Surface apart =
      shapes::merge(shapes::cube(), shapes::cube(Vec3(0.2, 0.2, 1.1), Vec3(0.8, 0.8, 2)));
  EXPECT_EQ(checkSurface(apart.V, apart.F).self_intersections, 0);
}

// Two triangles (faces 0 1 2 and 3 4 5 of the points), an open surface; its pair count.
int pairCount(const std::vector<Vec3>& points, const Triangles& F) {
  Points V(points.size(), 3);
  for (size_t i = 0; i < points.size(); ++i) V.row(i) = points[i];
  return checkSurface(V, F).self_intersections;
}

// Faces that share a vertex or an edge were not tested at all; they are tested for what they can
// do wrongly: cross away from the shared vertex, fold onto each other over the shared edge.
TEST(SurfaceCheck, NeighboursAreTestedAwayFromWhatTheyShare) {
  const Vec3 a(0, 0, 0), b(1, 0, 0), c(0.5, 1, 0);
  const Triangles edge_pair = (Triangles(2, 3) << 0, 1, 2, 0, 1, 3).finished();
  EXPECT_EQ(pairCount({a, b, c, Vec3(0.3, 0.5, 0)}, edge_pair), 1);     // folded onto the first
  EXPECT_EQ(pairCount({a, b, c, Vec3(0.3, -0.5, 0)}, edge_pair), 0);    // flat, other side
  EXPECT_EQ(pairCount({a, b, c, Vec3(0.3, 0.5, 1e-9)}, edge_pair), 0);  // a sliver of an angle
  // The same three vertices: a duplicate face (DuplicateFacesAreReportedAsSuch), no pair.
  EXPECT_EQ(pairCount({a, b, c}, (Triangles(2, 3) << 0, 1, 2, 0, 2, 1).finished()), 0);

  const Triangles vertex_pair = (Triangles(2, 3) << 0, 1, 2, 0, 3, 4).finished();
  // The second triangle's far edge pierces the first at (0.35, 0.35, 0).
  EXPECT_EQ(pairCount({a, b, c, Vec3(0.5, 0.2, -1), Vec3(0.2, 0.5, 1)}, vertex_pair), 1);
  // Flat, the second lying across the first; flat, beside it; and above it.
  EXPECT_EQ(pairCount({a, b, c, Vec3(1, 0.5, 0), Vec3(0.2, 1, 0)}, vertex_pair), 1);
  EXPECT_EQ(pairCount({a, b, c, Vec3(-1, 0.5, 0), Vec3(-0.2, 1, 0)}, vertex_pair), 0);
  EXPECT_EQ(pairCount({a, b, c, Vec3(0.5, 0.2, 1), Vec3(0.2, 0.5, 1)}, vertex_pair), 0);
  // Along the first's edge a-b: they meet on more than a point.
  EXPECT_EQ(pairCount({a, b, c, Vec3(0.5, 0, 0), Vec3(0.5, 0, 1)}, vertex_pair), 1);
}

// Blender hands over float32 coordinates, turned when a rotation was applied, times an unapplied
// scale in double. A subdivided bar turned so came out with 1 to 27 "self-intersecting" pairs at
// some scale between 1e-4 and 1e4; its near-coplanar neighbours (and the long thin triangles of
// fan-triangulated n-gon ends, now tested too) must pass at every scale, exactly.
TEST(SurfaceCheck, CleanSurfacesPassAtEveryScale) {
  const Mat3 generic =
      (Eigen::AngleAxisd(0.1, Vec3::UnitZ()) * Eigen::AngleAxisd(0.7, Vec3::UnitY()) *
       Eigen::AngleAxisd(0.3, Vec3::UnitX()))
          .toRotationMatrix();
  // 90 degrees about y as Blender's float32 sine and cosine make it.
  const Mat3 quarter = (Mat3() << -4.371139e-8, 0, 1, 0, 1, 0, -1, 0, -4.371139e-8).finished();
  const Surface bar = shapes::gridBox(Vec3(-0.5, -0.5, 0), Vec3(0.5, 0.5, 4), {4, 4, 16});
  const Surface fine_bar = shapes::gridBox(Vec3(-0.5, -0.5, 0), Vec3(0.5, 0.5, 4), {8, 8, 32});
  const Surface cylinder = shapes::prism(32, 1, 2), fine_cylinder = shapes::prism(64, 1, 2);
  EXPECT_NEAR(shapes::enclosedVolume(bar), 4, 1e-12);  // closed and facing out
  EXPECT_NEAR(shapes::enclosedVolume(cylinder), 16 * std::sin(2 * M_PI / 32) * 2, 1e-12);
  for (const auto& [name, surface, turn] :
       {std::make_tuple("bar", &bar, generic), std::make_tuple("bar", &bar, quarter),
        std::make_tuple("fine bar", &fine_bar, generic),
        std::make_tuple("cylinder", &cylinder, generic),
        std::make_tuple("cylinder", &cylinder, quarter),
        std::make_tuple("fine cylinder", &fine_cylinder, generic)})
    for (int power = -4; power <= 4; ++power)
      for (const double scale : {std::pow(10.0, power), double(float(std::pow(10.0, power)))}) {
        const Surface s = shapes::placed(*surface, turn, scale);
        const SurfaceReport r = checkSurface(s.V, s.F);
        EXPECT_TRUE(r.ok()) << name << " at scale " << scale << ": " << r.message();
      }
}

// The same shapes crossing each other are refused at every scale, with the same pairs.
TEST(SurfaceCheck, IntersectingSurfacesAreRefusedAtEveryScale) {
  const Mat3 turn = Eigen::AngleAxisd(0.4, Vec3(1, 2, 3).normalized()).toRotationMatrix();
  Surface shifted = shapes::prism(32, 1, 2);
  shifted.V.rowwise() += Eigen::RowVector3d(0.7, 0.3, 0.5);
  const Surface cylinders = shapes::merge(shapes::prism(32, 1, 2), shifted);
  // A bar whose top corner is pulled down through its bottom: its own faces cross, some of
  // them neighbours of the faces they cross.
  Surface dented = shapes::gridBox(Vec3(-0.5, -0.5, 0), Vec3(0.5, 0.5, 4), {4, 4, 16});
  int top_corner = 0;
  for (int i = 0; i < dented.V.rows(); ++i)
    if (dented.V.row(i) == Eigen::RowVector3d(0.5, 0.5, 4)) top_corner = i;
  dented.V.row(top_corner) << 0.3, 0.3, -0.5;
  for (const Surface* surface : {&cylinders, static_cast<const Surface*>(&dented)}) {
    const std::vector<std::array<int, 2>> at_one =
        checkSurface(shapes::placed(*surface, turn, 1).V, surface->F).intersecting_faces;
    ASSERT_FALSE(at_one.empty());
    for (int power = -4; power <= 4; ++power) {
      const Surface s = shapes::placed(*surface, turn, std::pow(10.0, power));
      const SurfaceReport r = checkSurface(s.V, s.F);
      EXPECT_EQ(r.intersecting_faces, at_one) << "scale 1e" << power << ": " << r.message();
      EXPECT_EQ(refusal(s), r.message());
    }
  }
}

TEST(SurfaceCheck, CleanShapesHaveNoProblems) {
  for (const Surface& s :
       {shapes::icosphere(4), shapes::torus(1.0, 0.25, 64, 24),
        shapes::merge(shapes::cube(), shapes::cube(Vec3::Constant(2), Vec3::Constant(3)))}) {
    const SurfaceReport r = checkSurface(s.V, s.F);
    EXPECT_TRUE(r.ok()) << r.message();
    EXPECT_EQ(r.message(), "surface is ok");
  }
}

TEST(SurfaceCheck, BadIndicesAndCoordinatesDoNotCrash) {
  Surface s = shapes::cube();
  s.F(3, 1) = 99;
  s.F(4, 2) = -1;
  SurfaceReport r = checkSurface(s.V, s.F);
  EXPECT_EQ(r.bad_indices, 2);
  EXPECT_EQ(r.message(), "2 face indices out of range for 8 vertices");
  EXPECT_EQ(refusal(s), r.message());
  EXPECT_THROW(weldVertices(s.V, s.F, 0), std::invalid_argument);

  s = shapes::cube();
  s.V(2, 1) = std::nan("");
  r = checkSurface(s.V, s.F);
  EXPECT_EQ(r.message(), "1 vertex has non-finite coordinates");
  EXPECT_EQ(refusal(s), r.message());

  EXPECT_EQ(checkSurface(Points(0, 3), Triangles(0, 3)).message(), "surface has no faces");
  EXPECT_EQ(refusal({Points(0, 3), Triangles(0, 3)}), "surface has no faces");
}

TEST(TetgenErrors, TetgenFailureBecomesRuntimeError) {
  // Two cubes 1e-12 apart pass our checks but TetGen sees their facets as one (its error 3).
  const Surface s =
      shapes::merge(shapes::cube(), shapes::cube(Vec3(0, 0, 1 + 1e-12), Vec3(1, 1, 2)));
  ASSERT_TRUE(checkSurface(s.V, s.F).ok());
  testing::internal::CaptureStdout();
  try {
    tetrahedralize(s.V, s.F);
    ADD_FAILURE() << "TetGen accepted the surface";
  } catch (const std::runtime_error& e) {
    EXPECT_TRUE(contains(e.what(), "tetrahedralize: TetGen failed: the surface intersects itself"))
        << e.what();
  }
  // What TetGen printed went into the message, not onto the console.
  EXPECT_EQ(testing::internal::GetCapturedStdout(), "");
  // The process survives and TetGen still works afterwards.
  const Surface cube = shapes::cube();
  expectFills(cube, tetrahedralize(cube.V, cube.F));
}

TEST(TetgenErrors, TetgenMergingVerticesIsRefused) {
  // A box 1e-10 thin: TetGen's tolerance merges its top and bottom corners.
  const Surface s = shapes::cube(Vec3::Zero(), Vec3(1, 1, 1e-10));
  ASSERT_TRUE(checkSurface(s.V, s.F).ok());
  try {
    tetrahedralize(s.V, s.F);
    FAIL() << "TetGen accepted the surface";
  } catch (const std::invalid_argument& e) {
    EXPECT_TRUE(contains(e.what(), "vertices TetGen merged as closer than its tolerance"))
        << e.what();
  }
}

TEST(TetgenErrors, EveryCodeHasAReason) {
  EXPECT_EQ(tetgenErrorMessage(1),
            "tetrahedralize: TetGen failed: out of memory (lower the quality or volume bounds)");
  EXPECT_EQ(tetgenErrorMessage(3), "tetrahedralize: TetGen failed: the surface intersects itself");
  for (int code : {2, 4, 5, 10}) EXPECT_FALSE(contains(tetgenErrorMessage(code), "error code"));
  EXPECT_EQ(tetgenErrorMessage(42), "tetrahedralize: TetGen failed: error code 42");
}

}  // namespace
}  // namespace tetdeform
