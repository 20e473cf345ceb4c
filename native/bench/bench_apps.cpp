// Benchmarks of the applications: the chain morph (Eq. 6) of a bar and its twisted state.
//   tetdeform_bench_apps morph <tets> <degrees> <samples> <repeats> <anchored 0|1>
//                        <predictor 0|1> [out.jsonl]
// The twisted state is the mesh bind of the bar's surface twisted analytically about its axis
// (compatibleState); the morph runs from rest to it at `samples` + 1 evenly spaced samples.
#include <omp.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "bench_common.h"
#include "tetdeform/bar.h"
#include "tetdeform/compatible.h"
#include "tetdeform/interpolation.h"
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

}  // namespace

int main(int argc, char** argv) {
  if (argc >= 8 && std::string(argv[1]) == "morph")
    return runMorph(std::atoi(argv[2]), std::atof(argv[3]), std::atoi(argv[4]),
                    std::atoi(argv[5]), std::atoi(argv[6]) != 0, std::atoi(argv[7]) != 0,
                    argc > 8 ? argv[8] : "bench/results/apps.jsonl");
  std::fprintf(stderr,
               "usage: %s morph <tets> <degrees> <samples> <repeats> <anchored 0|1> "
               "<predictor 0|1> [out.jsonl]\n",
               argv[0]);
  return 2;
}
