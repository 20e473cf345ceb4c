// Benchmarks of the applications: the chain morph (Eq. 6) of a bar and its twisted state, and
// deformation learning (Eq. 9) against plain deformation of the same edit and against MeshIK.
//   tetdeform_bench_apps morph <tets> <degrees> <samples> <repeats> <anchored 0|1>
//                        <predictor 0|1> [out.jsonl]
//   tetdeform_bench_apps learn <tets> <examples 1..4> <repeats> [out.jsonl]
// The twisted state is the mesh bind of the bar's surface twisted analytically about its axis
// (compatibleState); the morph runs from rest to it at `samples` + 1 evenly spaced samples.
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "bench_common.h"
#include "tetdeform/bar.h"
#include "tetdeform/compatible.h"
#include "tetdeform/interpolation.h"
#include "tetdeform/learning.h"
#include "tetdeform/meshik.h"
#include "tetdeform/metrics.h"

using namespace tetdeform;
using namespace tetdeform::bench;

namespace {

// Twist (radians) of the top face against the bottom face: a corner's angle about each face's
// centroid, tracked continuously through the sequence.
double faceTwist(const Points& X, const std::vector<int>& top, const std::vector<int>& bottom,
                 double previous) {
  auto angle = [&](const std::vector<int>& face) {
    Vec3 c = Vec3::Zero();
    for (int v : face) c += X.row(v).transpose();
    c /= face.size();
    return std::atan2(X(face[0], 1) - c.y(), X(face[0], 0) - c.x());
  };
  const double a = angle(top) - angle(bottom);
  return a + 2.0 * M_PI * std::round((previous - a) / (2.0 * M_PI));
}

int runMorph(int tets, double degrees, int n, int repeats, bool anchored, bool predictor,
             const std::string& out) {
  const TetMesh bar = makeBarWithTets(tets);
  const double L = 4.0;
  const std::vector<int> surface = boxSurfaceVertices(bar);
  Points targets(surface.size(), 3);
  for (size_t i = 0; i < surface.size(); ++i) targets.row(i) = bar.rest().row(surface[i]);
  const double tb = now();
  const CompatibleResult bind =
      compatibleState(bar, surface, twistAboutVertical(targets, degrees, L));
  const double bind_seconds = now() - tb;
  if (!bind.ok) {
    std::fprintf(stderr, "mesh bind failed: %s\n", bind.message.c_str());
    return 1;
  }
  const std::vector<Points> states{bar.rest(), bind.positions};
  std::vector<double> samples;
  for (int i = 0; i <= n; ++i) samples.push_back(static_cast<double>(i) / n);
  const std::vector<int> bottom = verticesWhere(bar, 2, 0.0), top = verticesWhere(bar, 2, L);
  InterpolationOptions opt;
  opt.predictor = predictor;
  std::vector<double> seconds;
  MorphResult m;
  for (int k = 0; k < repeats; ++k) {
    m = morphSequence(bar, states, samples, anchored ? bottom : std::vector<int>{}, opt);
    seconds.push_back(m.total_seconds);
  }
  int inverted = 0, max_iterations = 0, total_iterations = 0;
  double twist = 0.0, twist_error = 0.0, volume_error = 0.0;
  const double v0 = bar.totalRestVolume(),
               v1 = computeMetrics(bar, bind.positions, Metric::LSD).volume_ratio * v0;
  for (size_t i = 0; i < m.positions.size(); ++i) {
    const ResultMetrics q = computeMetrics(bar, m.positions[i], Metric::LSD);
    inverted += q.inverted;
    const double t = samples[i];
    twist = faceTwist(m.positions[i], top, bottom, twist);
    twist_error = std::max(twist_error, std::abs(twist * 180.0 / M_PI - t * degrees));
    const double blend = (1 - t) * v0 + t * v1;
    volume_error = std::max(volume_error, std::abs(q.volume_ratio * v0 - blend) / blend);
    max_iterations = std::max(max_iterations, m.samples[i].iterations);
    total_iterations += m.samples[i].iterations;
  }
  Record()
      .set("case", "bar_twist_morph")
      .set("tets", bar.numTets())
      .set("vertices", bar.numVertices())
      .set("degrees", degrees)
      .set("samples", n)
      .set("anchored", anchored ? 1 : 0)
      .set("predictor", predictor ? 1 : 0)
      .set("threads", omp_get_max_threads())
      .set("repeats", repeats)
      .set("status", statusName(m.status))
      .set("linear_solver", m.samples.size() > 1 ? m.samples[1].linear_solver : "")
      .set("seconds", median(seconds))
      .set("seconds_per_sample", median(seconds) / n)
      .set("max_iterations", max_iterations)
      .set("mean_iterations", static_cast<double>(total_iterations) / std::max(1, n - 1))
      .set("inverted", inverted)
      .set("max_twist_error_deg", twist_error)
      .set("max_volume_error", volume_error)
      .set("bind_seconds", bind_seconds)
      .set("peak_rss_mb", peakRssMb())
      .append(out);
  return m.status == Status::Converged ? 0 : 1;
}

// The 1 x 1 x 4 bar learns from up to four example poses (an elbow bend, a twist, an elbow bend
// the other way round the axis, the opposite twist); the edit moves the top face where a 60
// degree elbow has it, bottom anchored.
int runLearn(int tets, int n, int repeats, const std::string& out) {
  const TetMesh bar = makeBarWithTets(tets);
  const double L = 4.0;
  const Points& X = bar.rest();
  auto mirrored = [&](const Points& P) {  // the y-z bend turned to the x-z plane
    Points Q = P;
    Q.col(0) = P.col(1);
    Q.col(1) = P.col(0);
    return Q;
  };
  Points swapped = mirrored(X);
  const std::vector<Points> all{bendBar(X, L, M_PI / 2, true), twistAboutVertical(X, 90.0, L),
                                mirrored(bendBar(swapped, L, M_PI / 2, true)),
                                twistAboutVertical(X, -90.0, L)};
  const std::vector<Points> examples(all.begin(), all.begin() + n);
  const Points goal = bendBar(X, L, M_PI / 3, true);
  const std::vector<int> bottom = verticesWhere(bar, 2, 0.0), top = verticesWhere(bar, 2, L);
  Points targets(top.size(), 3);
  for (size_t k = 0; k < top.size(); ++k) targets.row(k) = goal.row(top[k]);
  Constraints c;
  c.addAnchors(bottom, X);
  c.addHandle(top, targets);

  std::vector<double> t_plain, t_learn, t_meshik, t_meshik_setup;
  SolveResult plain, learned;
  MeshIKResult meshik;
  std::vector<int> fixed = bottom;
  fixed.insert(fixed.end(), top.begin(), top.end());
  Points fixed_positions(fixed.size(), 3);
  for (size_t k = 0; k < fixed.size(); ++k)
    fixed_positions.row(k) = k < bottom.size() ? X.row(fixed[k]) : goal.row(fixed[k]);
  for (int r = 0; r < repeats; ++r) {
    double t0 = now();
    plain = solve(Objective(bar, Metric::LSD), c, X);
    t_plain.push_back(now() - t0);
    t0 = now();
    learned = solve(learningObjective(bar, bar, examples, true, Metric::LSD), c, X);
    t_learn.push_back(now() - t0);
    t0 = now();
    const MeshIK problem(bar, examples, fixed);
    meshik = problem.solve(fixed_positions);
    t_meshik.push_back(now() - t0);
    t_meshik_setup.push_back(meshik.setup_seconds);
  }
  std::string weights;
  for (int i = 0; i < learned.weights.size(); ++i)
    weights += (i ? " " : "") + std::to_string(learned.weights(i)).substr(0, 7);
  const ResultMetrics ql = computeMetrics(bar, learned.positions, Metric::LSD),
                      qp = computeMetrics(bar, plain.positions, Metric::LSD),
                      qm = computeMetrics(bar, meshik.positions, Metric::LSD);
  Record()
      .set("case", "bar_learning")
      .set("tets", bar.numTets())
      .set("vertices", bar.numVertices())
      .set("examples", n)
      .set("threads", omp_get_max_threads())
      .set("repeats", repeats)
      .set("status", statusName(learned.status))
      .set("linear_solver", learned.linear_solver)
      .set("seconds", median(t_learn))
      .set("iterations", learned.iterations)
      .set("cg_iterations", learned.cg_iterations)
      .set("exact_iterations", learned.exact_iterations)
      .set("element_seconds", learned.element_seconds)
      .set("solve_seconds", learned.solve_seconds)
      .set("plain_seconds", median(t_plain))
      .set("plain_element_seconds", plain.element_seconds)
      .set("plain_solve_seconds", plain.solve_seconds)
      .set("plain_iterations", plain.iterations)
      .set("plain_cg_iterations", plain.cg_iterations)
      .set("plain_exact_iterations", plain.exact_iterations)
      .set("ratio_to_plain", median(t_learn) / median(t_plain))
      .set("meshik_seconds", median(t_meshik))
      .set("meshik_setup_seconds", median(t_meshik_setup))
      .set("meshik_iterations", meshik.iterations)
      .set("weights", weights)
      .set("inverted", ql.inverted)
      .set("stretch", ql.stretch)
      .set("plain_stretch", qp.stretch)
      .set("meshik_stretch", qm.stretch)
      .set("meshik_inverted", qm.inverted)
      .set("peak_rss_mb", peakRssMb())
      .append(out);
  return learned.status == Status::Converged ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc >= 5 && std::string(argv[1]) == "learn")
    return runLearn(std::atoi(argv[2]), std::clamp(std::atoi(argv[3]), 1, 4), std::atoi(argv[4]),
                    argc > 5 ? argv[5] : "bench/results/apps.jsonl");
  if (argc >= 8 && std::string(argv[1]) == "morph")
    return runMorph(std::atoi(argv[2]), std::atof(argv[3]), std::atoi(argv[4]),
                    std::atoi(argv[5]), std::atoi(argv[6]) != 0, std::atoi(argv[7]) != 0,
                    argc > 8 ? argv[8] : "bench/results/apps.jsonl");
  std::fprintf(stderr,
               "usage: %s morph <tets> <degrees> <samples> <repeats> <anchored 0|1> "
               "<predictor 0|1> [out.jsonl]\n       %s learn <tets> <examples 1..4> <repeats> "
               "[out.jsonl]\n",
               argv[0], argv[0]);
  return 2;
}
