// Sessions across the samples of a morph (Eq. 6): new term weights, moved positions, moving
// anchors, the tangent predictor checked against finite differences of the minimiser path, and
// the Newton-decrement stop. Every solver output is checked for inverted tets.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cstdio>
#include <stdexcept>

#include "tetdeform/bar.h"
#include "tetdeform/compatible.h"
#include "tetdeform/flip_bound.h"
#include "tetdeform/interpolation.h"
#include "tetdeform/metrics.h"
#include "tetdeform/solver.h"

using namespace tetdeform;

namespace {

constexpr double kLength = 4.0;

// Two states of a 1 x 1 x 4 bar (192 tets): rest, and its mesh bind to the surface twisted 120
// degrees, turned 15 degrees about x and shifted, so that anchors on the bottom face move with t.
struct TwistBlend {
  TetMesh bar = makeBar(2, 2, 8, 1.0, 1.0, kLength, 6);
  std::vector<Points> states;
  std::vector<Term> terms;  // per state and tet; base[k]: term k's weight at state weight 1
  std::vector<double> base;
  std::vector<int> bottom = verticesWhere(bar, 2, 0.0);
  size_t half = 0;

  TwistBlend() {
    const std::vector<int> surface = boxSurfaceVertices(bar);
    Points targets(surface.size(), 3);
    for (size_t i = 0; i < surface.size(); ++i) targets.row(i) = bar.rest().row(surface[i]);
    const CompatibleResult r =
        compatibleState(bar, surface, twistAboutVertical(targets, 120.0, kLength));
    EXPECT_TRUE(r.ok) << r.message;
    const Eigen::Affine3d move = Eigen::Translation3d(0.1, 0.0, 0.05) *
                                 Eigen::AngleAxisd(15.0 * M_PI / 180.0, Vec3::UnitX());
    Points M1 = (r.positions * move.linear().transpose()).rowwise() +
                move.translation().transpose();
    states = {bar.rest(), M1};
    terms = interpolationTerms(bar, states, {0.5, 0.5});
    half = terms.size() / 2;
    for (const Term& t : terms) base.push_back(2.0 * t.weight);
  }
  // Term weights of the blend (1 - t, t), and their rate d/dt.
  std::vector<double> weights(double t) const {
    std::vector<double> w(base);
    for (size_t k = 0; k < w.size(); ++k) w[k] *= k < half ? 1.0 - t : t;
    return w;
  }
  std::vector<double> rate() const {
    std::vector<double> r(base);
    for (size_t k = 0; k < r.size(); ++k) r[k] *= k < half ? -1.0 : 1.0;
    return r;
  }
  Objective objective(double t) const {
    Objective obj(bar, terms, Metric::LSD);
    obj.setTermWeights(weights(t));
    return obj;
  }
  // Bottom anchored at the blend of its state positions (anchored), or rigid pins on state 0.
  Constraints constraints(double t, bool anchored) const {
    Constraints c;
    if (!anchored) {
      c.addCoordinatePins(rigidPins(states[0]));
      return c;
    }
    const Points blend = blendPositions(states, {1.0 - t, t});
    Points targets(bottom.size(), 3);
    for (size_t i = 0; i < bottom.size(); ++i) targets.row(i) = blend.row(bottom[i]);
    c.addHandle(bottom, targets);
    return c;
  }
  // d/dt of the constraints' targets (#points by 3).
  Points targetRate(bool anchored) const {
    Points r(anchored ? bottom.size() : 0, 3);
    for (int i = 0; i < r.rows(); ++i) r.row(i) = states[1].row(bottom[i]) - states[0].row(bottom[i]);
    return r;
  }
  double diagonal() const {
    return (bar.rest().colwise().maxCoeff() - bar.rest().colwise().minCoeff()).norm();
  }
  int inverted(const Points& X) const { return computeMetrics(bar, X, Metric::LSD).inverted; }
};

const TwistBlend& twistBlend() {
  static const TwistBlend b;
  return b;
}

// Runs the session until it has nothing left to do; returns the total iterations and the last
// run's status.
std::pair<int, Status> settle(Session& s) {
  int iterations = 0;
  Status status = Status::IterationLimit;
  for (int i = 0; i < 50 && (i == 0 || !s.done()); ++i) {
    const SolveResult r = s.run();
    iterations += r.iterations;
    status = r.status;
  }
  return {iterations, status};
}

// Moves the session to the blend at t: new weights and anchor targets.
void moveTo(Session& s, const TwistBlend& b, double t, bool anchored) {
  s.setTermWeights(b.weights(t));
  s.setConstraints(b.constraints(t, anchored));
}

// The Euler predictor x + dt v, cut at 0.9 of the flip bound.
Points predicted(const TwistBlend& b, const Points& X, const Points& v, double dt) {
  const Points step = dt * v;
  return X + std::min(1.0, 0.9 * flipBound(X, step, b.bar.tets(), 1.0 / 0.9)) * step;
}

SolverOptions tight() {
  SolverOptions o;
  o.gradient_tolerance = 1e-11;
  o.energy_tolerance = 0.0;
  return o;
}

}  // namespace

class Tangent : public testing::TestWithParam<bool> {};

// The tangent against the central difference (x(t + h) - x(t - h)) / 2h of tightly solved
// minimisers: with rigid pins (unanchored) and with the anchors moving along their blend.
TEST_P(Tangent, MatchesFiniteDifferencesOfTheMinimiserPath) {
  const bool anchored = GetParam();
  const TwistBlend& b = twistBlend();
  const double t = 0.4, h = 1e-3;
  Session s(b.objective(t), b.constraints(t, anchored), b.states[0], tight());
  ASSERT_EQ(settle(s).second, Status::Converged);
  ASSERT_EQ(b.inverted(s.positions()), 0);
  const Points v = s.tangent(b.rate(), b.targetRate(anchored));
  ASSERT_EQ(v.rows(), b.bar.numVertices());
  EXPECT_THROW(s.tangent(std::vector<double>(3, 0.0), b.targetRate(anchored)),
               std::invalid_argument);
  EXPECT_THROW(s.tangent(b.rate(), Points::Zero(b.bottom.size() + 1, 3)), std::invalid_argument);

  moveTo(s, b, t + h, anchored);
  ASSERT_EQ(settle(s).second, Status::Converged);
  const Points plus = s.positions();
  moveTo(s, b, t - h, anchored);
  ASSERT_EQ(settle(s).second, Status::Converged);
  const Points minus = s.positions();
  EXPECT_EQ(b.inverted(plus), 0);
  EXPECT_EQ(b.inverted(minus), 0);
  const Points fd = (plus - minus) / (2.0 * h);
  const double error = (fd - v).norm() / v.norm();
  std::printf("tangent (%s): |v| %.3g, relative error against central differences %.2e\n",
              anchored ? "anchors moving" : "rigid pins", v.norm(), error);
  EXPECT_LE(error, 1e-4);
  if (anchored) {  // the anchors' velocity is their targets' rate, exactly
    for (size_t i = 0; i < b.bottom.size(); ++i)
      EXPECT_LE((v.row(b.bottom[i]) - b.targetRate(true).row(i)).norm(), 1e-12);
  } else {  // pinned coordinates stay
    for (const CoordinatePin& p : rigidPins(b.states[0])) EXPECT_EQ(v(p.vertex, p.axis), 0.0);
  }
}

INSTANTIATE_TEST_SUITE_P(Constraints, Tangent, testing::Values(false, true),
                         [](const auto& info) { return info.param ? "Anchored" : "Pinned"; });

class SessionMorph : public testing::TestWithParam<bool> {};

// One session moved through t = 0.1 .. 0.9 (new weights, new anchor targets, the tangent
// predictor) lands where a fresh solve() of each blend does from the sample before.
TEST_P(SessionMorph, NewWeightsGiveTheFreshSolvesMinimisers) {
  const bool anchored = GetParam();
  const TwistBlend& b = twistBlend();
  Session s(b.objective(0.0), b.constraints(0.0, anchored), b.states[0]);
  double worst = 0.0;
  for (int i = 1; i <= 9; ++i) {
    const double t = 0.1 * i;
    const Points before = s.positions();
    const Points v = s.tangent(b.rate(), b.targetRate(anchored));
    moveTo(s, b, t, anchored);
    s.setPositions(predicted(b, before, v, 0.1));
    ASSERT_EQ(settle(s).second, Status::Converged) << "t = " << t;
    EXPECT_EQ(b.inverted(s.positions()), 0) << "t = " << t;
    const SolveResult fresh = solve(Objective(b.bar, interpolationTerms(b.bar, b.states, {1 - t, t}),
                                              Metric::LSD),
                                    b.constraints(t, anchored), before);
    ASSERT_EQ(fresh.status, Status::Converged) << "t = " << t;
    EXPECT_EQ(b.inverted(fresh.positions), 0) << "t = " << t;
    worst = std::max(worst, (s.positions() - fresh.positions).rowwise().norm().maxCoeff());
  }
  std::printf("session morph (%s): worst distance to the fresh solves / diagonal %.2e\n",
              anchored ? "anchored" : "pinned", worst / b.diagonal());
  EXPECT_LE(worst / b.diagonal(), 1e-6);
}

// The Newton-decrement stop reaches the energy test's minimisers in fewer iterations (19 samples
// predicted by two-step Adams-Bashforth on the tangents).
TEST_P(SessionMorph, DecrementStopConvergesInFewerIterations) {
  const bool anchored = GetParam();
  const TwistBlend& b = twistBlend();
  SolverOptions with_decrement;
  with_decrement.decrement_tolerance = 1e-7;
  std::vector<std::vector<Points>> samples(2);
  int total[2] = {0, 0};
  for (int run = 0; run < 2; ++run) {
    Session s(b.objective(0.0), b.constraints(0.0, anchored), b.states[0],
              run ? with_decrement : SolverOptions{});
    Points previous;
    for (int i = 1; i <= 19; ++i) {
      const double t = 0.05 * i;
      const Points before = s.positions();
      const Points v = s.tangent(b.rate(), b.targetRate(anchored));
      // Two-step Adams-Bashforth on the Davidenko equation: x + dt (3 v_n - v_{n-1}) / 2.
      const Points step = previous.size() ? Points(v + 0.5 * (v - previous)) : v;
      previous = v;
      moveTo(s, b, t, anchored);
      s.setPositions(predicted(b, before, step, 0.05));
      const auto [iterations, status] = settle(s);
      ASSERT_EQ(status, Status::Converged) << "t = " << t;
      EXPECT_EQ(b.inverted(s.positions()), 0) << "t = " << t;
      total[run] += iterations;
      samples[run].push_back(s.positions());
    }
  }
  double worst = 0.0;
  for (size_t i = 0; i < samples[0].size(); ++i)
    worst = std::max(worst, (samples[0][i] - samples[1][i]).rowwise().norm().maxCoeff());
  std::printf("decrement stop (%s): %d against %d Newton iterations in 19 samples, worst "
              "distance / diagonal %.2e\n",
              anchored ? "anchored" : "pinned", total[1], total[0], worst / b.diagonal());
  EXPECT_LT(total[1], total[0]);
  EXPECT_LE(worst / b.diagonal(), 1e-6);
}

INSTANTIATE_TEST_SUITE_P(Constraints, SessionMorph, testing::Values(false, true),
                         [](const auto& info) { return info.param ? "Anchored" : "Pinned"; });

TEST(Continuation, SetPositionsRefusesAnInvertedStartAndBadSizes) {
  const TwistBlend& b = twistBlend();
  Session s(b.objective(0.5), b.constraints(0.5, true), b.states[0]);
  settle(s);
  const Points before = s.positions();
  Points inverted = before;
  inverted.col(2) *= -1.0;  // a mirror: every tet inverted
  EXPECT_THROW(s.setPositions(inverted), std::invalid_argument);
  EXPECT_THROW(s.setPositions(Points::Zero(3, 3)), std::invalid_argument);
  EXPECT_THROW(s.setTermWeights(std::vector<double>(b.terms.size() - 1, 1.0)),
               std::invalid_argument);
  std::vector<double> negative = b.weights(0.5);
  negative[7] = -1.0;
  EXPECT_THROW(s.setTermWeights(negative), std::invalid_argument);
  EXPECT_EQ(s.positions(), before);  // refused: nothing changed
  EXPECT_TRUE(s.done());
  // A start away from the minimiser with the anchors off their targets: carried back to them.
  Points moved = b.states[0];
  s.setPositions(moved);
  EXPECT_FALSE(s.done());
  ASSERT_EQ(settle(s).second, Status::Converged);
  EXPECT_EQ(b.inverted(s.positions()), 0);
  EXPECT_LE((s.positions() - before).rowwise().norm().maxCoeff() / b.diagonal(), 1e-6);
}
