// Core benchmark: the bar bend 90 + twist 90 edit at a given size with a given solver, and the
// per-tet element throughput. One case per process, so peak RSS is the case's own.
//
//   tetdeform_bench_core edit <tets> <newton-cholmod|newton-cg|paper> [repeats] [time_cap_s] [out]
//   tetdeform_bench_core elements <tets> [repeats] [out]
//   tetdeform_bench_core sphere <segments> <rings> <degrees> [repeats] [time_cap_s] [out]
//   tetdeform_bench_core cage <points per group> [repeats] [out]
#include <omp.h>

#include <Eigen/Geometry>
#include <cstdio>
#include <cstdlib>
#include <numeric>
#include <string>

#include "../../tests/native/meshing_shapes.h"
#include "../../tests/native/sphere_edit.h"
#include "../src/assembly.h"
#include "bench_common.h"
#include "tetdeform/bar.h"
#include "tetdeform/cage.h"
#include "tetdeform/embedding.h"
#include "tetdeform/metrics.h"
#include "tetdeform/solver.h"
#include "tetdeform/tetrahedralize.h"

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

int solveAndRecord(const std::string& name, const std::string& solver, const Objective& obj,
                   const Constraints& c, const Points& start, const SolverOptions& opt,
                   int repeats, const std::string& out, const Record& extra);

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
  return solveAndRecord("bar_bend90_twist90", solver, obj, c, bar.rest(), opt, repeats, out,
                        Record());
}

// Solves `repeats` times and appends the median time with the last run's figures to out;
// `extra` holds the case's own fields (placed after the mesh size).
int solveAndRecord(const std::string& name, const std::string& solver, const Objective& obj,
                   const Constraints& c, const Points& start, const SolverOptions& opt,
                   int repeats, const std::string& out, const Record& extra) {
  const TetMesh& mesh = obj.mesh();
  std::vector<double> seconds;
  SolveResult r;
  for (int k = 0; k < repeats; ++k) {
    r = solve(obj, c, start, opt);
    seconds.push_back(r.total_seconds);
  }
  const ResultMetrics m = computeMetrics(mesh, r.positions, obj.metric());
  const double t = median(seconds);
  Record()
      .set("case", name)
      .set("tets", mesh.numTets())
      .set("vertices", mesh.numVertices())
      .extend(extra)
      .set("metric", metricName(obj.metric()))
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

// Issue 11, item 15: the UV sphere edit of tests/native/sphere_edit.h, tetrahedralize timed.
int runSphere(int segments, int rings, double degrees, int repeats, double cap,
              const std::string& out) {
  const double t0 = now();
  const test::SphereEdit e = test::sphereEdit(segments, rings, degrees);
  const double mesh_seconds = now() - t0;
  SolverOptions opt;
  opt.time_limit_seconds = cap;
  return solveAndRecord("uv_sphere_rotate_y_translate", "newton", Objective(e.mesh, Metric::LSD),
                        e.constraints, e.mesh.rest(), opt, repeats, out,
                        Record()
                            .set("segments", segments)
                            .set("rings", rings)
                            .set("degrees", degrees)
                            .set("mesh_seconds", mesh_seconds));
}

// Issue 11, item 16: the 25.6k-tet voxel cage (resolution 16) of a 256 x 128 UV sphere, the
// sphere embedded; its `points` lowest vertices anchored and `points` highest moved up by 0.5,
// five Newton iterations.
int runCage(int points, int repeats, const std::string& out) {
  const shapes::Surface s = shapes::uvSphere(256, 128);
  const TetrahedralizeResult built = voxelCage(s.V, s.F, {16, 1});
  const TetMesh cage(built.vertices, built.tets);
  const Embedding e = embed(cage.rest(), cage.tets(), s.V);
  std::vector<int> order(s.V.rows());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return s.V(a, 2) < s.V(b, 2); });
  const std::vector<int> low(order.begin(), order.begin() + points),
      high(order.rbegin(), order.rbegin() + points);
  Points anchors(points, 3), targets(points, 3);
  for (int i = 0; i < points; ++i) {
    anchors.row(i) = s.V.row(low[i]);
    targets.row(i) = s.V.row(high[i]) + Eigen::RowVector3d(0.0, 0.0, 0.5);
  }
  Constraints c;
  c.addPoints(embeddedPoints(e, low), anchors);
  c.addPoints(embeddedPoints(e, high), targets);
  SolverOptions opt;
  opt.max_iterations = 5;
  return solveAndRecord("voxel_cage_points", "newton", Objective(cage, Metric::LSD), c,
                        cage.rest(), opt, repeats, out,
                        Record().set("points_per_group", points).set("embedded", int(s.V.rows())));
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
  if (mode == "sphere" && argc >= 5)
    return runSphere(std::atoi(argv[2]), std::atoi(argv[3]), std::atof(argv[4]),
                     argc > 5 ? std::atoi(argv[5]) : 3, argc > 6 ? std::atof(argv[6]) : 0.0,
                     argc > 7 ? argv[7] : defaultOut("core"));
  if (mode == "cage" && argc >= 3)
    return runCage(std::atoi(argv[2]), argc > 3 ? std::atoi(argv[3]) : 3,
                   argc > 4 ? argv[4] : defaultOut("core"));
  std::fprintf(stderr,
               "usage: %s edit <tets> <newton-cholmod|newton-cg|paper> [repeats] [cap_s] [out]\n"
               "       %s elements <tets> [repeats] [out]\n"
               "       %s sphere <segments> <rings> <degrees> [repeats] [cap_s] [out]\n"
               "       %s cage <points per group> [repeats] [out]\n",
               argv[0], argv[0], argv[0], argv[0]);
  return 2;
}
