// The untangler (Garanzha et al. 2021): derivatives against finite differences, mesh binds of a
// bar to a 360 degree twisted surface, a target with no flip-free interior, and a cage fit.
#include <gtest/gtest.h>

#include <random>

#include "test_util.h"
#include "tetdeform/bar.h"
#include "tetdeform/compatible.h"
#include "tetdeform/embedding.h"
#include "tetdeform/metrics.h"

using namespace tetdeform;

namespace {

Points surfaceTargets(const TetMesh& bar, const std::vector<int>& surface) {
  Points targets(surface.size(), 3);
  for (size_t i = 0; i < surface.size(); ++i) targets.row(i) = bar.rest().row(surface[i]);
  return targets;
}

}  // namespace

TEST(Untangle, RegularizedDeterminantIsChi) {
  for (double D : {-3.0, -1e-3, 0.0, 0.5, 2.0})
    for (double eps : {1e-4, 0.1, 1.0})
      EXPECT_NEAR(regularizedDeterminant(D, eps), 0.5 * (D + std::sqrt(eps * eps + D * D)),
                  1e-12 * (1 + std::abs(D)));
  EXPECT_GT(regularizedDeterminant(-1e6, 1e-3), 0.0);  // no cancellation to zero
}

TEST(Untangle, EnergyGradientMatchesFiniteDifferences) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (Metric m : {Metric::LSD, Metric::IMR})
    for (double eps : {1e-2, 0.3})
      for (int trial = 0; trial < 8; ++trial) {
        Mat3 J = test::randomJ(rng);
        if (trial % 2) J.col(0) = -J.col(0);  // inverted
        Mat3 P;
        regularizedEnergy(m, J, eps, &P);
        const double h = 1e-6;
        for (int i = 0; i < 9; ++i) {
          Mat3 Jp = J, Jm = J;
          Jp.data()[i] += h;
          Jm.data()[i] -= h;
          const double fd =
              (regularizedEnergy(m, Jp, eps) - regularizedEnergy(m, Jm, eps)) / (2 * h);
          EXPECT_NEAR(P.data()[i], fd, 1e-5 * (1 + std::abs(fd))) << metricName(m) << " " << i;
        }
      }
  EXPECT_THROW(regularizedEnergy(Metric::ARAP, Mat3::Identity(), 1.0), std::invalid_argument);
}

TEST(Untangle, ProblemGradientMatchesFiniteDifferences) {
  // A tangled bar with fixed vertices and a data term on embedded points.
  const TetMesh bar = makeBar(2, 2, 3, 1.0, 1.0, 1.5, 6);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  Points X = bar.rest();
  for (int v = 0; v < X.rows(); ++v)
    for (int c = 0; c < 3; ++c) X(v, c) += u(rng);
  UntangleProblem p;
  p.mesh = &bar;
  p.fixed.assign(bar.numVertices(), 0);
  p.fixed[0] = p.fixed[5] = 1;
  MeshPoint q;
  q.vertex = {1, 2, 3, 4};
  q.weight = {0.1, 0.2, 0.3, 0.4};
  p.points = {q, MeshPoint::atVertex(7)};
  p.targets = Points::Constant(2, 3, 0.2);
  p.data_weight = 10.0;
  for (double eps : {1e-2, 1.0}) {
    Points G;
    p.energy(X, eps, &G);
    const double h = 1e-6;
    for (int v = 0; v < X.rows(); ++v)
      for (int c = 0; c < 3; ++c) {
        Points Xp = X, Xm = X;
        Xp(v, c) += h;
        Xm(v, c) -= h;
        const double fd = p.fixed[v] ? 0.0 : (p.energy(Xp, eps) - p.energy(Xm, eps)) / (2 * h);
        EXPECT_NEAR(G(v, c), fd, 1e-5 * (1 + std::abs(fd))) << v << " " << c;
      }
  }
}

TEST(Untangle, MeshBindToATwist360IsFlipFreeWithTheSurfaceExact) {
  // Straight-line handle continuation cannot reach a full turn: the surface is put there at
  // once and the interior untangled from its rest positions.
  const TetMesh bar = makeBar(4, 4, 16, 1.0, 1.0, 4.0, 6);
  const std::vector<int> surface = boxSurfaceVertices(bar);
  const Points targets = twistAboutVertical(surfaceTargets(bar, surface), 360, 4.0);
  const CompatibleResult r = compatibleState(bar, surface, targets);
  ASSERT_TRUE(r.ok) << r.message;
  EXPECT_EQ(computeMetrics(bar, r.positions, Metric::LSD).inverted, 0);
  EXPECT_GT(r.min_det, 0.0);
  for (size_t i = 0; i < surface.size(); ++i)
    EXPECT_EQ((r.positions.row(surface[i]) - targets.row(i)).norm(), 0.0);
  std::printf("mesh bind twist 360: %d iterations, %.3f s, min det %.3f\n", r.iterations,
              r.seconds, r.min_det);
}

TEST(Untangle, HeldTetsInvertedInTheTargetAreRefusedUpFrontAndNamed) {
  // A mirror image turns every tet inside out; the 2 x 2 x 4 bar has tets with all four
  // vertices on the surface, which no interior placement changes: refused before untangling.
  // One surface vertex is left free, so the targets make no whole surface to check.
  const TetMesh bar = makeBar(2, 2, 4, 1.0, 1.0, 2.0, 6);
  std::vector<int> surface = boxSurfaceVertices(bar);
  surface.pop_back();
  Points targets = surfaceTargets(bar, surface);
  targets.col(0) = -targets.col(0);
  const CompatibleResult r = compatibleState(bar, surface, targets);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.untangle_stop, UntangleStop::HeldInverted);
  EXPECT_EQ(r.target_problem, TargetProblem::None);
  ASSERT_FALSE(r.held_inverted.empty());
  std::vector<char> on_surface(bar.numVertices(), 0);
  for (int v : surface) on_surface[v] = 1;
  for (int t : r.held_inverted)
    for (int a = 0; a < 4; ++a) EXPECT_TRUE(on_surface[bar.tets()(t, a)]) << "tet " << t;
  const int t = r.held_inverted.front();
  const std::string named = "tet " + std::to_string(t) + " with vertices " +
                            std::to_string(bar.tets()(t, 0)) + " " +
                            std::to_string(bar.tets()(t, 1));
  EXPECT_NE(r.message.find(named), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("all four vertices of each are on the surface"), std::string::npos)
      << r.message;
  EXPECT_NE(r.message.find("interior vertices"), std::string::npos) << r.message;
  EXPECT_EQ(r.iterations, 0);  // nothing tried
}

TEST(Untangle, MirroredTargetIsRefusedAsInsideOut) {
  // The whole surface mirrored encloses minus the rest volume: no positive tets fill it, which
  // is said at once (it used to be "held tets", or a stagnation blamed on self-intersection).
  const TetMesh bar = makeBar(2, 2, 4, 1.0, 1.0, 2.0, 6);
  const std::vector<int> surface = boxSurfaceVertices(bar);
  Points targets = surfaceTargets(bar, surface);
  targets.col(0) = -targets.col(0);
  const CompatibleResult r = compatibleState(bar, surface, targets);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.target_problem, TargetProblem::InsideOut);
  EXPECT_EQ(r.message,
            "no flip-free interior found for the target: the target surface is inside out "
            "(mirrored): it encloses a volume of -2 where the rest shape encloses 2");
  EXPECT_EQ(r.iterations, 0);  // nothing tried
  EXPECT_FALSE(r.inverted.empty());
  EXPECT_LE(r.min_det, 0.0);
}

TEST(Untangle, AMirroredPieceIsNamed) {
  // Two bars in one mesh, the second mirrored in place: the total volume stays positive, the
  // second piece's is negative, and the message says which piece.
  const TetMesh one = makeBar(2, 2, 4, 1.0, 1.0, 2.0, 6);
  const int n = one.numVertices();
  Points rest(2 * n, 3);
  rest << one.rest(), one.rest().rowwise() + Eigen::RowVector3d(3, 0, 0);
  Tets tets(2 * one.numTets(), 4);
  tets << one.tets(), (one.tets().array() + n).matrix();
  const TetMesh two(rest, tets);
  std::vector<int> surface = boxSurfaceVertices(one);
  for (int v : boxSurfaceVertices(one)) surface.push_back(v + n);
  Points targets(surface.size(), 3);
  for (size_t i = 0; i < surface.size(); ++i) targets.row(i) = rest.row(surface[i]);
  for (size_t i = surface.size() / 2; i < surface.size(); ++i)
    targets(i, 0) = 7 - targets(i, 0);  // x -> 3.5 - (x - 3.5)
  const CompatibleResult r = compatibleState(two, surface, targets);
  EXPECT_EQ(r.target_problem, TargetProblem::InsideOut);
  EXPECT_NE(r.message.find("the target surface (the piece through vertex " + std::to_string(n) +
                           ") is inside out (mirrored): it encloses a volume of -2 where the "
                           "rest shape encloses 2"),
            std::string::npos)
      << r.message;
}

TEST(Untangle, StopsOnStagnationWhenNoFillExistsAndSaysWhere) {
  // A cube filled by 12 tets around one free centre vertex, a corner pulled down through the
  // bottom: every tet can move, but no centre position is inside all 12 faces. The untangler
  // must stop because it stopped improving, long before its caps, and the message say that the
  // target surface intersects itself, and where.
  Points V(9, 3);
  for (int c = 0; c < 8; ++c) V.row(c) << (c & 1), ((c >> 1) & 1), ((c >> 2) & 1);
  V.row(8) << 0.5, 0.5, 0.5;
  const int faces[12][3] = {{0, 2, 3}, {0, 3, 1}, {4, 5, 7}, {4, 7, 6}, {0, 1, 5}, {0, 5, 4},
                            {2, 6, 7}, {2, 7, 3}, {0, 4, 6}, {0, 6, 2}, {1, 3, 7}, {1, 7, 5}};
  Tets T(12, 4);
  for (int f = 0; f < 12; ++f) T.row(f) << faces[f][0], faces[f][1], faces[f][2], 8;
  const TetMesh cube(V, T);  // orients each tet positively
  std::vector<int> corners = {0, 1, 2, 3, 4, 5, 6, 7};
  Points targets = V.topRows(8);
  targets.row(7) << 0.5, 0.5, -0.5;
  const CompatibleResult r = compatibleState(cube, corners, targets);
  EXPECT_FALSE(r.ok);
  EXPECT_TRUE(r.held_inverted.empty());
  EXPECT_EQ(r.untangle_stop, UntangleStop::Stagnated);
  EXPECT_EQ(r.target_problem, TargetProblem::SelfIntersecting);
  EXPECT_EQ(r.message.rfind("no flip-free interior found for the target: the target surface "
                            "intersects itself: 6 pairs of its faces meet, first the triangles "
                            "through vertices ",
                            0),
            0u)
      << r.message;
  EXPECT_NE(r.message.find("stagnated"), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("stay inverted"), std::string::npos) << r.message;
  EXPECT_EQ(r.message.find('?'), std::string::npos) << r.message;
  EXPECT_LT(r.seconds, 1.0);
  std::printf("cube with a corner through its bottom: %s (%.3f s)\n", r.message.c_str(), r.seconds);
}

TEST(Untangle, CageFitIsFlipFreeWithASmallResidual) {
  // A coarse cage around a dense bar, fitted to the dense bar twisted by 180 degrees.
  const TetMesh cage = makeBar(2, 2, 8, 1.0, 1.0, 4.0, 6);
  const TetMesh dense = makeBar(4, 4, 16, 1.0, 1.0, 4.0, 6);
  const Embedding e = embed(cage.rest(), cage.tets(), dense.rest());
  std::vector<int> all(dense.numVertices());
  for (int i = 0; i < dense.numVertices(); ++i) all[i] = i;
  const Points targets = twistAboutVertical(dense.rest(), 180, 4.0);
  const CompatibleResult r = fitCage(cage, embeddedPoints(e, all), targets);
  ASSERT_TRUE(r.ok) << r.message;
  EXPECT_EQ(computeMetrics(cage, r.positions, Metric::LSD).inverted, 0);
  ASSERT_EQ(r.residual.rows(), dense.numVertices());
  EXPECT_LT((r.residual - (targets - applyEmbedding(e, r.positions))).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT(r.max_residual, 0.15);  // a 2 x 2 cage cannot follow the twist exactly
  std::printf("cage fit twist 180: max residual %.4f, %d iterations, %.3f s\n", r.max_residual,
              r.iterations, r.seconds);
}
