// The morph's samples (Eq. 6) solved by one Session moved along the path (setTermWeights,
// setConstraints, setPositions at the tangent predictor, the Newton-decrement stop), against a
// fresh solve() per sample from the linear extrapolation of the two before (what morphSequence
// did), in the same run: the ~10k-tet bar and its mesh bind twisted by `degrees`.
//   tetdeform_bench_continuation <tets> <degrees> <samples> <repeats> <anchored 0|1>
//                                [out.jsonl]
// Solves the samples t = 1/samples .. 1 - 1/samples; reports Newton iterations per sample
// (mean, max), seconds (median of the repeats) and the largest distance between the methods.
#include <omp.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>

#include "bench_common.h"
#include "tetdeform/bar.h"
#include "tetdeform/compatible.h"
#include "tetdeform/flip_bound.h"
#include "tetdeform/interpolation.h"
#include "tetdeform/metrics.h"

using namespace tetdeform;
using namespace tetdeform::bench;

namespace {

struct Run {
  std::vector<Points> samples;
  std::vector<int> iterations;
  double seconds = 0.0, tangent_seconds = 0.0;
  bool ok = true;
};

// X + alpha D with alpha <= 1 at 0.9 of the exact flip bound.
Points cut(const TetMesh& mesh, const Points& X, const Points& D) {
  return X + std::min(1.0, 0.9 * flipBound(X, D, mesh.tets(), 1.0 / 0.9)) * D;
}

class Morph {
 public:
  Morph(const TetMesh& bar, const std::vector<Points>& states, bool anchored)
      : bar_(bar), states_(states) {
    if (anchored) anchors_ = verticesWhere(bar, 2, 0.0);
    terms_ = interpolationTerms(bar, states, {0.5, 0.5});
    for (const Term& t : terms_) base_.push_back(2.0 * t.weight);
  }

  // Term weights of the blend (1 - t, t) over both states' terms, and their rate d/dt.
  std::vector<double> weights(double t, bool rate = false) const {
    std::vector<double> w(base_);
    for (size_t k = 0; k < w.size(); ++k)
      w[k] *= k < w.size() / 2 ? (rate ? -1.0 : 1.0 - t) : (rate ? 1.0 : t);
    return w;
  }
  // Anchors at the blend of their state positions, or rigid pins on `start`.
  Constraints constraints(double t, const Points& start) const {
    Constraints c;
    if (anchors_.empty()) {
      c.addCoordinatePins(rigidPins(start));
      return c;
    }
    const Points blend = blendPositions(states_, {1.0 - t, t});
    Points targets(anchors_.size(), 3);
    for (size_t i = 0; i < anchors_.size(); ++i) targets.row(i) = blend.row(anchors_[i]);
    c.addHandle(anchors_, targets);
    return c;
  }
  Points targetRate() const {
    Points r(anchors_.size(), 3);
    for (size_t i = 0; i < anchors_.size(); ++i)
      r.row(i) = states_[1].row(anchors_[i]) - states_[0].row(anchors_[i]);
    return r;
  }

  // One Session; the predictor is two-step Adams-Bashforth on the tangents (Euler at the first
  // sample): x + dt (3 v_n - v_{n-1}) / 2, cut at the flip bound.
  Run session(int n, double decrement_tolerance) const {
    Run out;
    const double t0 = now();
    SolverOptions opt;
    opt.decrement_tolerance = decrement_tolerance;
    Objective obj(bar_, terms_, Metric::LSD);
    obj.setTermWeights(weights(0.0));
    auto s = std::make_unique<Session>(obj, constraints(0.0, states_[0]), states_[0], opt);
    const double dt = 1.0 / n;
    Points previous;
    for (int i = 1; i < n && out.ok; ++i) {
      const double t = i * dt;
      const double tt = now();
      const Points v = s->tangent(weights(0.0, true), targetRate());
      out.tangent_seconds += now() - tt;
      const Points step = previous.size() ? Points(v + 0.5 * (v - previous)) : v;
      previous = v;
      const Points X = cut(bar_, s->positions(), dt * step);
      if (anchors_.empty()) {
        // Pins are bound with the session: the 3-2-1 set picked on M_0 grows ill-conditioned as
        // the bar turns (a full turn: 177 iterations at one sample, another branch), so an
        // unanchored morph binds a session per sample with pins re-picked on its start.
        obj.setTermWeights(weights(t));
        s = std::make_unique<Session>(obj, constraints(t, X), X, opt);
      } else {
        s->setTermWeights(weights(t));
        s->setConstraints(constraints(t, states_[0]));
        s->setPositions(X);
      }
      int iterations = 0;
      for (int k = 0; k < 50 && (k == 0 || !s->done()); ++k) {
        const SolveResult r = s->run();
        iterations += r.iterations;
        out.ok = r.status == Status::Converged;
      }
      out.iterations.push_back(iterations);
      out.samples.push_back(s->positions());
    }
    out.seconds = now() - t0;
    return out;
  }

  // A fresh solve() per sample from the linear extrapolation of the two samples before, taken
  // when it lowers the energy (morphSequence's predictor).
  Run fresh(int n) const {
    Run out;
    const double t0 = now();
    Points X0 = states_[0], X1 = states_[0];
    for (int i = 1; i < n && out.ok; ++i) {
      const double t = static_cast<double>(i) / n;
      const Objective obj(bar_, interpolationTerms(bar_, states_, {1.0 - t, t}), Metric::LSD);
      Points start = X1;
      if (i > 1) {
        const Points guess = cut(bar_, X1, X1 - X0);
        if (obj.energy(guess) < obj.energy(X1)) start = guess;
      }
      const SolveResult r = solve(obj, constraints(t, start), start);
      out.ok = r.status == Status::Converged;
      out.iterations.push_back(r.iterations);
      out.samples.push_back(r.positions);
      X0 = X1;
      X1 = r.positions;
    }
    out.seconds = now() - t0;
    return out;
  }

 private:
  const TetMesh& bar_;
  const std::vector<Points>& states_;
  std::vector<int> anchors_;
  std::vector<Term> terms_;
  std::vector<double> base_;  // term weights at state weight 1
};

Record summary(const std::string& prefix, const TetMesh& bar, const Run& r,
               const std::vector<double>& seconds) {
  int inverted = 0, total = 0, most = 0;
  for (size_t i = 0; i < r.samples.size(); ++i) {
    inverted += computeMetrics(bar, r.samples[i], Metric::LSD).inverted;
    total += r.iterations[i];
    most = std::max(most, r.iterations[i]);
  }
  return Record()
      .set(prefix + "ok", r.ok ? 1 : 0)
      .set(prefix + "seconds", median(seconds))
      .set(prefix + "mean_iterations", static_cast<double>(total) / r.iterations.size())
      .set(prefix + "max_iterations", most)
      .set(prefix + "inverted", inverted);
}

int runContinuation(int tets, double degrees, int n, int repeats, bool anchored,
                    const std::string& out) {
  const TetMesh bar = makeBarWithTets(tets);
  const double L = 4.0;
  const std::vector<int> surface = boxSurfaceVertices(bar);
  Points targets(surface.size(), 3);
  for (size_t i = 0; i < surface.size(); ++i) targets.row(i) = bar.rest().row(surface[i]);
  const CompatibleResult bind =
      compatibleState(bar, surface, twistAboutVertical(targets, degrees, L));
  if (!bind.ok) {
    std::fprintf(stderr, "mesh bind failed: %s\n", bind.message.c_str());
    return 1;
  }
  const std::vector<Points> states{bar.rest(), bind.positions};
  const Morph morph(bar, states, anchored);
  const double decrement = 1e-7;
  Run session, fresh;
  std::vector<double> session_seconds, fresh_seconds, tangent_seconds;
  for (int k = 0; k < repeats; ++k) {  // alternated, so that both see the same load
    session = morph.session(n, decrement);
    fresh = morph.fresh(n);
    session_seconds.push_back(session.seconds);
    tangent_seconds.push_back(session.tangent_seconds);
    fresh_seconds.push_back(fresh.seconds);
  }
  const double diag = (bar.rest().colwise().maxCoeff() - bar.rest().colwise().minCoeff()).norm();
  double distance = 0.0;
  for (size_t i = 0; i < std::min(session.samples.size(), fresh.samples.size()); ++i)
    distance = std::max(distance,
                        (session.samples[i] - fresh.samples[i]).rowwise().norm().maxCoeff());
  Record()
      .set("case", "bar_twist_morph_session")
      .set("tets", bar.numTets())
      .set("degrees", degrees)
      .set("samples_solved", n - 1)
      .set("anchored", anchored ? 1 : 0)
      .set("threads", omp_get_max_threads())
      .set("repeats", repeats)
      .set("decrement_tolerance", decrement)
      .extend(summary("session_", bar, session, session_seconds))
      .set("session_tangent_seconds", median(tangent_seconds))
      .extend(summary("fresh_", bar, fresh, fresh_seconds))
      .set("max_distance_over_diagonal", distance / diag)
      .set("peak_rss_mb", peakRssMb())
      .append(out);
  return session.ok && fresh.ok ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc >= 6)
    return runContinuation(std::atoi(argv[1]), std::atof(argv[2]), std::atoi(argv[3]),
                           std::atoi(argv[4]), std::atoi(argv[5]) != 0,
                           argc > 6 ? argv[6] : "bench/results/apps.jsonl");
  std::fprintf(stderr,
               "usage: %s <tets> <degrees> <samples> <repeats> <anchored 0|1> [out.jsonl]\n",
               argv[0]);
  return 2;
}
