// Timings of the meshing layer: surface check and TetGen on a ~100k-face closed mesh, cages,
// and embedding 1M points in a ~10k-tet cage. Appends JSON lines to argv[1] (default
// bench/results/meshing.jsonl, relative to the working directory).
#include <filesystem>
#include <functional>
#include <random>
#include <string>
#include <utility>

#include "../../tests/native/meshing_shapes.h"
#include "bench_common.h"
#include "tetdeform/cage.h"
#include "tetdeform/embedding.h"
#include "tetdeform/surface_check.h"
#include "tetdeform/tetrahedralize.h"

using namespace tetdeform;
using bench::Record;

namespace {

constexpr int kRuns = 3;
constexpr int kPoints = 1000000;

// Median wall time of kRuns calls of f.
double medianSeconds(const std::function<void()>& f) {
  std::vector<double> times;
  for (int run = 0; run < kRuns; ++run) {
    const double start = bench::now();
    f();
    times.push_back(bench::now() - start);
  }
  return bench::median(times);
}

// The size fields every record carries.
void setSizes(Record& r, int tets, int vertices, int points) {
  r.set("tets", tets).set("vertices", vertices).set("points", points);
}
void setSizes(Record& r, const TetrahedralizeResult& mesh, int points) {
  setSizes(r, static_cast<int>(mesh.tets.rows()), static_cast<int>(mesh.vertices.rows()), points);
}

// Runs one case: body fills the record and returns its seconds; a thrown error becomes the status.
void runCase(const std::string& path, const std::string& name, double target_seconds,
             const std::function<double(Record&)>& body) {
  Record r;
  r.set("case", name);
  std::string status = "ok";
  double seconds = NAN;
  try {
    seconds = body(r);
  } catch (const std::exception& e) {
    status = std::string("error: ") + e.what();
  }
  r.set("seconds", seconds).set("target_seconds", target_seconds);
  r.set("meets_target", seconds <= target_seconds ? "yes" : "no");
  r.set("peak_rss_mb", bench::peakRssMb()).set("status", status);
  r.append(path);
}

// n points uniformly in the ball of radius `radius` around the origin.
Points pointsInBall(int n, double radius, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-radius, radius);
  Points P(n, 3);
  for (int i = 0; i < n;) {
    const Vec3 p(u(rng), u(rng), u(rng));
    if (p.norm() < radius) P.row(i++) = p;
  }
  return P;
}

// The surface with each vertex moved radially by a random factor in 1 +- amplitude / 2.
shapes::Surface jitter(shapes::Surface s, double amplitude, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  for (Eigen::Index i = 0; i < s.V.rows(); ++i) s.V.row(i) *= 1 + amplitude * u(rng);
  return s;
}

void benchTetrahedralize(const std::string& path) {
  // 224 x 224 x 2 = 100352 faces. The exact lattice is full of cospherical vertex sets, TetGen's
  // slowest case; a 0.1% (peak to peak) radial jitter is closer to a modelled or scanned surface.
  const shapes::Surface lattice = shapes::torus(1.0, 0.35, 224, 224);
  const shapes::Surface jittered = jitter(lattice, 1e-3, 3);
  const int nv = static_cast<int>(lattice.V.rows());
  runCase(path, "check_surface_100k_faces", 2.0, [&](Record& r) {
    SurfaceReport report;
    const double s = medianSeconds([&] { report = checkSurface(jittered.V, jittered.F); });
    setSizes(r, 0, nv, 0);
    r.set("faces", report.faces).set("self_intersections", report.self_intersections);
    return s;
  });
  for (const auto& [name, surface] :
       {std::make_pair("jittered_torus", &jittered), std::make_pair("lattice_torus", &lattice)}) {
    runCase(path, std::string("tetrahedralize_100k_faces_") + name, 10.0, [&](Record& r) {
      TetrahedralizeResult mesh;
      const double s = medianSeconds([&] { mesh = tetrahedralize(surface->V, surface->F); });
      setSizes(r, mesh, 0);
      r.set("faces", static_cast<int>(surface->F.rows()));
      r.set("options", "quality 2, preserve_surface");
      return s;
    });
  }
  runCase(path, "voxel_cage_100k_faces_resolution_64", 1.0, [&](Record& r) {
    TetrahedralizeResult cage;
    const double s = medianSeconds([&] { cage = voxelCage(lattice.V, lattice.F, {64, 1}); });
    setSizes(r, cage, 0);
    r.set("faces", static_cast<int>(lattice.F.rows()));
    return s;
  });
}

void benchEmbedding(const std::string& path, const std::string& name,
                    const TetrahedralizeResult& cage, const Points& P) {
  Embedding e;
  runCase(path, "embed_1M_points_" + name + "_cage", 1.0, [&](Record& r) {
    const double s = medianSeconds([&] { e = embed(cage.vertices, cage.tets, P); });
    setSizes(r, cage, static_cast<int>(P.rows()));
    r.set("outside", e.outside);
    return s;
  });
  const Points X = cage.vertices * 1.1;
  runCase(path, "apply_embedding_1M_points_" + name + "_cage", 0.020, [&](Record& r) {
    Points out;
    const double s = medianSeconds([&] { out = applyEmbedding(e, X); });
    setSizes(r, cage, static_cast<int>(P.rows()));
    r.set("output", "new array each call");
    return s;
  });
  runCase(path, "apply_embedding_1M_points_" + name + "_cage_into_buffer", 0.020, [&](Record& r) {
    Points out(P.rows(), 3);
    const double s = medianSeconds([&] { applyEmbedding(e, X, out); });
    setSizes(r, cage, static_cast<int>(P.rows()));
    r.set("output", "caller's buffer");
    return s;
  });
  // The smooth embedding (issue 27): the vertex gradients (a pass over the cage's tets), then
  // four 3x3 products a point on top of the linear sum.
  const TetMesh mesh(cage.vertices, cage.tets);
  const Eigen::VectorXd smoothness = Eigen::VectorXd::Constant(mesh.numVertices(), 0.75);
  const Points bent = cage.vertices + 0.1 * cage.vertices.array().square().matrix();
  runCase(path, "apply_smooth_embedding_1M_points_" + name + "_cage_into_buffer", 0.080,
          [&](Record& r) {
            Points out(P.rows(), 3);
            const double s =
                medianSeconds([&] { applySmoothEmbedding(e, mesh, smoothness, bent, out); });
            setSizes(r, cage, static_cast<int>(P.rows()));
            r.set("output", "caller's buffer");
            return s;
          });
}

}  // namespace

int main(int argc, char** argv) {
  const std::string path = argc > 1 ? argv[1] : "bench/results/meshing.jsonl";
  const auto parent = std::filesystem::path(path).parent_path();
  if (!parent.empty()) std::filesystem::create_directories(parent);

  benchTetrahedralize(path);

  // ~10k-tet cages: a 12^3 box grid (6 tets a cell) and TetGen's mesh of a sphere.
  const Points inside = pointsInBall(kPoints, 0.95, 1);
  benchEmbedding(path, "box", boxCage((Points(2, 3) << -1, -1, -1, 1, 1, 1).finished(), 12),
                 inside);
  const shapes::Surface sphere = shapes::icosphere(3);
  TetrahedralizeOptions fine;
  fine.max_volume = 4.0 / 10000;
  const TetrahedralizeResult tetgen_cage = tetrahedralize(sphere.V, sphere.F, fine);
  benchEmbedding(path, "tetgen", tetgen_cage, inside);

  // Points outside the cage take the nearest-tet search.
  const Points far = pointsInBall(100000, 3.0, 2);
  runCase(path, "embed_100k_points_mostly_outside_tetgen_cage", 1.0, [&](Record& r) {
    Embedding e;
    const double s = medianSeconds([&] { e = embed(tetgen_cage.vertices, tetgen_cage.tets, far); });
    setSizes(r, tetgen_cage, static_cast<int>(far.rows()));
    r.set("outside", e.outside);
    return s;
  });
  return 0;
}
