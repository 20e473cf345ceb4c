// Session (live editing): handle sweeps followed within a per-update budget, every iterate
// flip-free, a jump followed over several updates, and the converged shape equal to a fresh
// solve of the final targets.
#include <gtest/gtest.h>

#include <cstdio>
#include <limits>
#include <stdexcept>

#include "bar_edits.h"
#include "tetdeform/metrics.h"
#include "tetdeform/solver.h"

using namespace tetdeform;

namespace {

const TetMesh& sessionBar() {
  static const TetMesh bar = makeBar(3, 3, 12, 1.0, 1.0, 4.0, 6);
  return bar;
}

// The bar's 90 degree bend (bar_edits.h) the fraction t of the way, about the top's centre.
Mat4 partialBend(double t) {
  return interpolateTransform(Mat4::Identity(), test::barEdits()[2].transform, t,
                              Vec3(0.5, 0.5, 4.0));
}

double maxDistance(const Points& a, const Points& b) {
  return (a - b).rowwise().norm().maxCoeff();
}

double diagonal(const TetMesh& m) {
  return (m.rest().colwise().maxCoeff() - m.rest().colwise().minCoeff()).norm();
}

// Runs the session until it has nothing left to do; returns the last run's result. It runs at
// least once: on a fast machine the updates before may have settled it already, and the
// result to check is then that of one more run from the settled state.
SolveResult settle(Session& session) {
  SolveResult r = session.run(0.01);
  for (int i = 1; i < 200 && !session.done(); ++i) r = session.run(0.01);
  return r;
}

}  // namespace

TEST(Session, SweepIsFlipFreeAndSettlesOnAFreshSolve) {
  const TetMesh& bar = sessionBar();
  const Objective obj(bar, Metric::LSD);
  Session session(obj, test::barConstraints(bar, Mat4::Identity()), bar.rest());
  int updates_reached = 0;
  for (int k = 1; k <= 60; ++k) {
    session.setConstraints(test::barConstraints(bar, partialBend(k / 60.0)));
    const SolveResult r = session.run(0.005);
    EXPECT_GE(r.iterations, 1);
    EXPECT_EQ(computeMetrics(bar, session.positions(), Metric::LSD).inverted, 0) << "update " << k;
    updates_reached += r.reach_iterations > 0;
  }
  // A 1.5 degree step is one continuation step: most updates reach their targets in budget.
  EXPECT_GE(updates_reached, 50);
  const SolveResult last = settle(session);
  ASSERT_TRUE(session.done());
  EXPECT_EQ(statusName(last.status), std::string("converged"));

  const SolveResult fresh = solve(obj, test::barConstraints(bar, partialBend(1.0)), bar.rest());
  ASSERT_EQ(fresh.status, Status::Converged);
  const double difference = maxDistance(session.positions(), fresh.positions) / diagonal(bar);
  std::printf("sweep: converged live vs fresh solve, max distance / diagonal %.3g\n", difference);
  EXPECT_LE(difference, 1e-6);
}

TEST(Session, AJumpIsFollowedOverSeveralUpdatesWithoutInverting) {
  const TetMesh& bar = sessionBar();
  const Objective obj(bar, Metric::LSD);
  Session session(obj, test::barConstraints(bar, Mat4::Identity()), bar.rest());
  // A 180 degree twist at once: more than one continuation step, each a flip-free iterate.
  session.setConstraints(test::barConstraints(bar, test::barEdits()[4].transform));
  int runs = 0, reached_at = 0;
  while (!session.done() && runs < 200) {
    const SolveResult r = session.run(1e-9);  // the budget lets one iteration through
    ++runs;
    EXPECT_EQ(r.iterations, 1);
    EXPECT_EQ(computeMetrics(bar, session.positions(), Metric::LSD).inverted, 0) << "run " << runs;
    if (!reached_at && r.reach_iterations) reached_at = runs;
  }
  EXPECT_TRUE(session.done());
  EXPECT_GT(reached_at, 1);  // followed over several updates
  const SolveResult fresh =
      solve(obj, test::barConstraints(bar, test::barEdits()[4].transform), bar.rest());
  EXPECT_LE(maxDistance(session.positions(), fresh.positions) / diagonal(bar), 1e-6);
}

TEST(Session, TargetsChangedMidwayGoOnFromWhereTheHandlesAre) {
  const TetMesh& bar = sessionBar();
  const Objective obj(bar, Metric::LSD);
  Session session(obj, test::barConstraints(bar, Mat4::Identity()), bar.rest());
  session.setConstraints(test::barConstraints(bar, test::barEdits()[4].transform));
  session.run(1e-9);  // part of the twist
  // The hand comes back before the twist was reached: the handles turn back from where they
  // are, without a jump to the twist's end or back to rest.
  session.setConstraints(test::barConstraints(bar, test::barEdits()[3].transform));
  settle(session);
  const SolveResult fresh =
      solve(obj, test::barConstraints(bar, test::barEdits()[3].transform), bar.rest());
  EXPECT_LE(maxDistance(session.positions(), fresh.positions) / diagonal(bar), 1e-6);
  EXPECT_LE(handleError(test::barConstraints(bar, test::barEdits()[3].transform),
                        session.positions(), bar.rest()),
            1e-6);
}

TEST(Session, RefusesBadInputAndOtherConstraints) {
  const TetMesh& bar = sessionBar();
  const Objective obj(bar, Metric::LSD);
  Points flat = bar.rest();
  flat.col(2).setZero();
  EXPECT_THROW(Session(obj, test::barConstraints(bar, Mat4::Identity()), flat),
               std::invalid_argument);
  Session session(obj, test::barConstraints(bar, Mat4::Identity()), bar.rest());
  Constraints other;
  other.addAnchors(verticesWhere(bar, 2, 0.0), bar.rest());
  EXPECT_THROW(session.setConstraints(other), std::invalid_argument);
  Mat4 bad = Mat4::Identity();
  bad(0, 3) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(session.setConstraints(test::barConstraints(bar, bad)), std::invalid_argument);
  // The refused constraints changed nothing: the session still solves its own.
  session.setConstraints(test::barConstraints(bar, partialBend(0.5)));
  settle(session);
  EXPECT_TRUE(session.done());
  EXPECT_EQ(computeMetrics(bar, session.positions(), Metric::LSD).inverted, 0);
}
