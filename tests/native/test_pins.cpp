// Coordinate pins: single coordinates held at their start values, alone (masked in the assembled
// system) and together with linear point rows (left out of the reduced basis).
#include <gtest/gtest.h>

#include "bar_edits.h"
#include "tetdeform/metrics.h"
#include "tetdeform/solver.h"

using namespace tetdeform;

namespace {

void expectPinsHeld(const Constraints& c, const Points& start, const Points& X) {
  for (const CoordinatePin& p : c.pins)
    EXPECT_EQ(X(p.vertex, p.axis), start(p.vertex, p.axis)) << p.vertex << " " << p.axis;
}

}  // namespace

TEST(Pins, HeldAloneAndTheEditStillConverges) {
  // The bottom anchored, the top moved by a handle; the free middle vertices' x pinned.
  const TetMesh bar = makeBar(2, 2, 8, 1.0, 1.0, 4.0, 6);
  Constraints c = test::barConstraints(bar, test::barEdits()[3].transform);  // twist 90
  for (int v : verticesWhere(bar, 2, 2.0)) c.pins.push_back({v, 0});
  SolveResult r;
  for (LinearSolver linear : {LinearSolver::Cholesky, LinearSolver::CG}) {  // CG: two-level
    SolverOptions opt;
    opt.linear = linear;
    r = solve(Objective(bar, Metric::LSD), c, bar.rest(), opt);
    EXPECT_EQ(r.status, Status::Converged) << r.linear_solver << ": " << r.message;
    EXPECT_EQ(computeMetrics(bar, r.positions, Metric::LSD).inverted, 0);
    expectPinsHeld(c, bar.rest(), r.positions);
  }
  // Pinning changes the answer: without the pins the middle turns.
  const SolveResult free = solve(Objective(bar, Metric::LSD),
                                 test::barConstraints(bar, test::barEdits()[3].transform),
                                 bar.rest());
  EXPECT_GT((free.positions - r.positions).cwiseAbs().maxCoeff(), 1e-3);
}

TEST(Pins, HeldWithLinearPointRows) {
  const TetMesh bar = makeBar(2, 2, 8, 1.0, 1.0, 4.0, 6);
  Constraints c;
  c.addAnchors(verticesWhere(bar, 2, 0.0), bar.rest());
  // A weighted point of the top face raised by 0.3 (a linear row), and pins on the middle.
  const std::vector<int> top = verticesWhere(bar, 2, 4.0);
  MeshPoint p;
  for (int k = 0; k < 4; ++k) p.vertex[k] = top[k], p.weight[k] = 0.25;
  Points target(1, 3);
  target.row(0) = p.position(bar.rest()).transpose() + Vec3(0, 0, 0.3).transpose();
  c.addPoints({p}, target);
  for (int v : verticesWhere(bar, 2, 2.0)) c.pins.push_back({v, 1});
  const SolveResult r = solve(Objective(bar, Metric::LSD), c, bar.rest());
  EXPECT_EQ(r.status, Status::Converged) << r.message;
  EXPECT_EQ(computeMetrics(bar, r.positions, Metric::LSD).inverted, 0);
  EXPECT_LT(r.handle_error, 1e-9);
  expectPinsHeld(c, bar.rest(), r.positions);
}

TEST(Pins, ConflictsAreRejected) {
  const TetMesh bar = makeBar(1, 1, 2, 1.0, 1.0, 2.0, 6);
  Constraints c;
  c.addAnchors({0}, bar.rest());
  c.pins.push_back({0, 1});
  EXPECT_EQ(solve(Objective(bar, Metric::LSD), c, bar.rest()).status, Status::InvalidInput);
  Constraints bad;
  EXPECT_THROW(bad.addCoordinatePins({{0, 3}}), std::invalid_argument);
}
