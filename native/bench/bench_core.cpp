// Core benchmark: the bar bend 90 + twist 90 edit at a given size with a given solver, and the
// per-tet element throughput. One case per process, so peak RSS is the case's own.
//
//   tetdeform_bench_core edit <tets> <newton-cholmod|newton-cg|paper> [repeats] [time_cap_s] [out]
//   tetdeform_bench_core elements <tets> [repeats] [out]
#include <omp.h>

#include <Eigen/Geometry>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "../src/assembly.h"
#include "bench_common.h"
#include "tetdeform/bar.h"
#include "tetdeform/metrics.h"
#include "tetdeform/solver.h"

using namespace tetdeform;
using namespace tetdeform::bench;

namespace {

// Twist the top end by 90 degrees about the bar's axis, then bend the bar by 90 degrees along an
// arc of its length (the paper's Fig. 3 edits combined).
Mat4 bendTwist() {
  const double L = 4.0, r = L / (M_PI / 2);
  const Eigen::Affine3d bend = Eigen::Translation3d(0.5, 0.5 + r, r) *
                               Eigen::AngleAxisd(-M_PI / 2, Vec3::UnitX()) *
                               Eigen::Translation3d(-0.5, -0.5, -L);
  const Eigen::Affine3d twist = Eigen::Translation3d(0.5, 0.5, L) *
                                Eigen::AngleAxisd(M_PI / 2, Vec3::UnitZ()) *
                                Eigen::Translation3d(-0.5, -0.5, -L);
  return (bend * twist).matrix();
}

std::string defaultOut(const std::string& name) { return "bench/results/" + name + ".jsonl"; }

int runEdit(int tets, const std::string& solver, int repeats, double cap, const std::string& out) {
  const TetMesh bar = makeBarWithTets(tets);
  Constraints c;
  c.addAnchors(verticesWhere(bar, 2, 0.0), bar.rest());
  c.addHandleTransform(verticesWhere(bar, 2, 4.0), bendTwist());
  const Objective obj(bar, Metric::LSD);
  SolverOptions opt;
  opt.time_limit_seconds = cap;
  if (solver == "paper") {
    opt.mode = SolverMode::Paper;
    opt.max_iterations = 100000;
  } else {
    opt.linear = solver == "newton-cg" ? LinearSolver::CG : LinearSolver::Cholesky;
  }
  std::vector<double> seconds;
  SolveResult r;
  for (int k = 0; k < repeats; ++k) {
    r = solve(obj, c, bar.rest(), opt);
    seconds.push_back(r.total_seconds);
  }
  const ResultMetrics m = computeMetrics(bar, r.positions, Metric::LSD);
  const double t = median(seconds);
  Record()
      .set("case", "bar_bend90_twist90")
      .set("tets", bar.numTets())
      .set("vertices", bar.numVertices())
      .set("metric", "lsd")
      .set("solver", solver)
      .set("linear_solver", r.linear_solver)
      .set("threads", omp_get_max_threads())
      .set("repeats", repeats)
      .set("iterations", r.iterations)
      .set("cg_iterations", r.cg_iterations)
      .set("reach_iterations", r.reach_iterations)
      .set("exact_iterations", r.exact_iterations)
      .set("seconds", t)
      .set("seconds_per_iteration", t / std::max(1, r.iterations))
      .set("element_seconds", r.element_seconds)
      .set("solve_seconds", r.solve_seconds)
      .set("peak_rss_mb", peakRssMb())
      .set("energy", r.energy)
      .set("volume_ratio", m.volume_ratio)
      .set("stretch", m.stretch)
      .set("min_det", m.min_det)
      .set("inverted", m.inverted)
      .set("handle_error", r.handle_error)
      .set("status", statusName(r.status))
      .append(out);
  return 0;
}

// Tets per second for energy, energy + gradient, and energy + gradient + projected Hessian
// assembled into the sparse pattern, on a bent bar (so the Hessians need projection).
int runElements(int tets, int repeats, const std::string& out) {
  const TetMesh bar = makeBarWithTets(tets);
  const Objective obj(bar, Metric::LSD);
  Points X = bar.rest();
  for (int v = 0; v < X.rows(); ++v) X(v, 0) += 0.05 * X(v, 2) * X(v, 2);
  Assembler assembler(obj, std::vector<char>(bar.numVertices(), 0), false);
  Eigen::VectorXd g;
  for (int threads : {1, omp_get_max_threads()}) {
    omp_set_num_threads(threads);
    for (const char* what : {"energy", "gradient", "projected_hessian"}) {
      std::vector<double> seconds;
      for (int k = 0; k < repeats; ++k) {
        const double t0 = now();
        if (std::string(what) == "energy")
          obj.energy(X);
        else
          assembler.evaluate(
              X, &g, std::string(what) == "gradient" ? HessianKind::None : HessianKind::Projected);
        seconds.push_back(now() - t0);
      }
      const double t = median(seconds);
      Record()
          .set("case", std::string("elements_") + what)
          .set("tets", bar.numTets())
          .set("vertices", bar.numVertices())
          .set("metric", "lsd")
          .set("threads", threads)
          .set("repeats", repeats)
          .set("seconds", t)
          .set("tets_per_second", bar.numTets() / t)
          .set("tets_per_second_per_core", bar.numTets() / t / threads)
          .set("peak_rss_mb", peakRssMb())
          .append(out);
    }
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string mode = argc > 1 ? argv[1] : "";
  if (mode == "edit" && argc >= 4)
    return runEdit(std::atoi(argv[2]), argv[3], argc > 4 ? std::atoi(argv[4]) : 3,
                   argc > 5 ? std::atof(argv[5]) : 0.0, argc > 6 ? argv[6] : defaultOut("core"));
  if (mode == "elements" && argc >= 3)
    return runElements(std::atoi(argv[2]), argc > 3 ? std::atoi(argv[3]) : 5,
                       argc > 4 ? argv[4] : defaultOut("core"));
  std::fprintf(stderr,
               "usage: %s edit <tets> <newton-cholmod|newton-cg|paper> [repeats] [cap_s] [out]\n"
               "       %s elements <tets> [repeats] [out]\n",
               argv[0], argv[0]);
  return 2;
}
