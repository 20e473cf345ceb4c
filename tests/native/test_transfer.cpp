// Deformation transfer (Eq. 7) without anchors: the rigid motion the gradients leave free is
// taken from where the source's deformation carries the target, so that what the source leaves
// in place stays in place (issue 19, item 2: a bent bar's base, on a target twice as thick, moved
// by 0.08 of the bar's length when the fit weighed every vertex by its volume alone).
#include <gtest/gtest.h>

#include <cstdio>

#include "tetdeform/bar.h"
#include "tetdeform/interpolation.h"
#include "tetdeform/metrics.h"
#include "tetdeform/transfer.h"

using namespace tetdeform;

namespace {

constexpr double kLength = 6.0;

const TetMesh& thinBar() {
  static const TetMesh bar = makeBar(4, 4, 24, 1.0, 1.0, kLength);
  return bar;
}

// The thin bar's tets with its cross-section scaled about the axis: a compatible target.
TetMesh thickBar(double thickness) {
  Points V = thinBar().rest();
  V.leftCols<2>() = (V.leftCols<2>().array() - 0.5) * thickness + 0.5;
  return TetMesh(V, thinBar().tets());
}

Points rows(const Points& X, const std::vector<int>& vertices) {
  Points P(vertices.size(), 3);
  for (size_t k = 0; k < vertices.size(); ++k) P.row(k) = X.row(vertices[k]);
  return P;
}

struct BaseMotion {
  double placement;  // how far the base's best rigid fit (rest to result) moves it
  double most;       // how far its farthest vertex moved (placement and the base's own warp)
};

BaseMotion baseMotion(const TetMesh& mesh, const Points& X) {
  const std::vector<int> base = verticesWhere(mesh, 2, 0.0);
  const Points rest = rows(mesh.rest(), base), moved = rows(X, base);
  const Mat4 fit = rigidFit(rest, moved, std::vector<double>(base.size(), 1.0));
  const Points placed = (rest * fit.topLeftCorner<3, 3>().transpose()).rowwise() +
                        fit.topRightCorner<3, 1>().transpose();
  return {(placed - rest).rowwise().norm().maxCoeff(), (moved - rest).rowwise().norm().maxCoeff()};
}

// The degrees the top face turned (its best rigid fit rest to X).
double topTurn(const TetMesh& mesh, const Points& X) {
  const std::vector<int> top = verticesWhere(mesh, 2, kLength);
  const Mat4 fit =
      rigidFit(rows(mesh.rest(), top), rows(X, top), std::vector<double>(top.size(), 1.0));
  return Eigen::AngleAxisd(Mat3(fit.topLeftCorner<3, 3>())).angle() * 180.0 / M_PI;
}

// The target with the source's gradients, unanchored, the reference its rest carried by the
// source's per-vertex displacement (the compatible case).
SolveResult unanchored(const TetMesh& target, const Points& source_deformed) {
  const Points reference = target.rest() + (source_deformed - thinBar().rest());
  return transfer(target, deformationGradients(thinBar(), source_deformed), {}, reference);
}

}  // namespace

// The bar bent 90 degrees by pure bending, its base in place; a target twice as thick bends
// about half as far. Its base stays where the source's is, as the anchored transfer holds it.
TEST(Transfer, UnanchoredTargetKeepsTheBaseTheSourceKeeps) {
  const Points bent = bendBar(thinBar().rest(), kLength, M_PI / 2);
  const TetMesh target = thickBar(2.0);
  const SolveResult free = unanchored(target, bent);
  ASSERT_EQ(free.status, Status::Converged) << free.message;
  EXPECT_EQ(computeMetrics(target, free.positions, Metric::LSD).inverted, 0);
  const std::vector<int> base = verticesWhere(target, 2, 0.0);
  const SolveResult anchored =
      transfer(target, deformationGradients(thinBar(), bent), base, target.rest());
  ASSERT_EQ(anchored.status, Status::Converged) << anchored.message;
  const BaseMotion motion = baseMotion(target, free.positions);
  std::printf(
      "unanchored 2x thick target: base placed within %.2e, farthest base vertex %.2e "
      "(bar length %.0f); top turned %.2f degrees, anchored %.2f, source %.2f\n",
      motion.placement, motion.most, kLength, topTurn(target, free.positions),
      topTurn(target, anchored.positions), topTurn(thinBar(), bent));
  EXPECT_LT(motion.placement, 1e-3 * kLength);
  EXPECT_LT(motion.most, 5e-3 * kLength);  // the rest is the base's own warp: it is not held flat
  EXPECT_NEAR(topTurn(target, free.positions), topTurn(target, anchored.positions), 1.0);
}

// An elbow: the source leaves its lower quarter undeformed and in place. The target's lower
// quarter takes the identity there and stays in place whole, not only its base.
TEST(Transfer, UnanchoredTargetKeepsWhatTheSourceLeavesInPlace) {
  const Points bent = bendBar(thinBar().rest(), kLength, M_PI / 2, true);
  const TetMesh target = thickBar(2.0);
  const SolveResult free = unanchored(target, bent);
  ASSERT_EQ(free.status, Status::Converged) << free.message;
  EXPECT_EQ(computeMetrics(target, free.positions, Metric::LSD).inverted, 0);
  double lower = 0.0;
  for (int v = 0; v < target.numVertices(); ++v)
    if (target.rest()(v, 2) < 0.2 * kLength)
      lower = std::max(lower, (free.positions.row(v) - target.rest().row(v)).norm());
  std::printf("elbow: the target's lower fifth moved at most %.2e\n", lower);
  EXPECT_LT(lower, 1e-3 * kLength);
}

// A source moved as a whole (no deformation) moves a target of other proportions with it.
TEST(Transfer, UnanchoredTargetFollowsATranslatedSource) {
  const TetMesh target = thickBar(2.0);
  const Vec3 shift(0.3, -2.0, 1.5);
  const Points moved = thinBar().rest().rowwise() + shift.transpose();
  const SolveResult free = unanchored(target, moved);
  ASSERT_EQ(free.status, Status::Converged) << free.message;
  const Points expected = target.rest().rowwise() + shift.transpose();
  EXPECT_LT((free.positions - expected).rowwise().norm().maxCoeff(), 1e-9);
}
