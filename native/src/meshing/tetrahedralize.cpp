#include "tetdeform/tetrahedralize.h"

#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <mutex>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "geometry.h"
#include "tet_boundary.h"
#include "tetdeform/surface_check.h"

#define TETLIBRARY
#include <tetgen.h>

namespace tetdeform {

namespace {

constexpr double kMaxTetsForVolumeBound = 5e7;

void checkOptions(const TetrahedralizeOptions& opt) {
  // Delaunay refinement cannot be expected to terminate for radius-edge bounds below 1.
  if (!(opt.quality == 0 || opt.quality >= 1))
    throw std::invalid_argument("tetrahedralize: quality must be 0 (off) or at least 1, got " +
                                std::to_string(opt.quality));
  if (!(opt.max_volume >= 0) || !(opt.max_relative_volume >= 0))
    throw std::invalid_argument("tetrahedralize: volume bounds must be 0 (off) or positive");
  if (!(opt.weld_tolerance >= 0))
    throw std::invalid_argument("tetrahedralize: weld tolerance must not be negative");
}

// The tightest of the volume bounds, absolute (0 = none).
double volumeBound(const Points& V, const TetrahedralizeOptions& opt) {
  const double box = (V.colwise().maxCoeff() - V.colwise().minCoeff()).prod();
  const double relative = opt.max_relative_volume * box;
  const double bound = opt.max_volume > 0 && relative > 0 ? std::min(opt.max_volume, relative)
                                                          : std::max(opt.max_volume, relative);
  // A typo such as 1e-9 would make TetGen fill all memory: refuse bounds that could ask for
  // more tets than any deformation here can use.
  if (bound > 0 && box / bound > kMaxTetsForVolumeBound)
    throw std::invalid_argument(
        "tetrahedralize: the volume bound is too small (it allows over " +
        std::to_string(static_cast<long long>(kMaxTetsForVolumeBound)) +
        " tets in the bounding box); raise max_volume or max_relative_volume");
  return bound;
}

// Command line for TetGen: PLC input (p), zero-based output (z), quiet (Q), and the bounds.
std::string switches(const Points& V, const TetrahedralizeOptions& opt) {
  std::ostringstream s;
  s.precision(17);
  s << "pzQ";
  if (opt.preserve_surface) s << "Y";
  if (opt.quality > 0) s << "q" << opt.quality;
  if (const double volume = volumeBound(V, opt); volume > 0) s << "a" << volume;
  return s.str();
}

// Copies the surface (its vertices first in V, #V by 3, then any interior points) into
// TetGen's input; tetgenio frees the arrays in its destructor.
void fillInput(const Points& V, const Triangles& F, tetgenio& in) {
  in.firstnumber = 0;
  in.numberofpoints = static_cast<int>(V.rows());
  in.pointlist = new REAL[3 * V.rows()];
  std::copy(V.data(), V.data() + V.size(), in.pointlist);
  in.numberoffacets = static_cast<int>(F.rows());
  in.facetlist = new tetgenio::facet[F.rows()];
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    tetgenio::facet& facet = in.facetlist[f];
    tetgenio::init(&facet);
    facet.numberofpolygons = 1;
    facet.polygonlist = new tetgenio::polygon[1];
    tetgenio::init(&facet.polygonlist[0]);
    facet.polygonlist[0].numberofvertices = 3;
    facet.polygonlist[0].vertexlist = new int[3]{F(f, 0), F(f, 1), F(f, 2)};
  }
}

// Sends the process's stdout to a temporary file while alive: TetGen prints diagnostics even
// when quiet (Q), and they belong in our error message, not on the user's console.
class StdoutCapture {
 public:
  StdoutCapture() {
    std::fflush(stdout);
    file_ = std::tmpfile();
    if (file_ != nullptr) saved_ = dup(STDOUT_FILENO);
    if (saved_ >= 0) dup2(fileno(file_), STDOUT_FILENO);
  }
  ~StdoutCapture() {
    restore();
    if (file_ != nullptr) std::fclose(file_);
  }
  // What was printed, on one line and shortened; stdout goes back to where it was.
  std::string text() {
    restore();
    if (file_ == nullptr) return "";
    std::rewind(file_);
    std::string out;
    for (int c; (c = std::fgetc(file_)) != EOF && out.size() < kMaxChars;) {
      const bool space = std::isspace(c);
      if (!space) out += static_cast<char>(c);
      if (space && !out.empty() && out.back() != ' ') out += ' ';
    }
    while (!out.empty() && out.back() == ' ') out.pop_back();
    return out;
  }

 private:
  static constexpr size_t kMaxChars = 400;
  void restore() {
    if (saved_ < 0) return;
    std::fflush(stdout);
    dup2(saved_, STDOUT_FILENO);
    close(saved_);
    saved_ = -1;
  }
  std::FILE* file_ = nullptr;
  int saved_ = -1;
};

// Runs TetGen's pipeline for the switches we use (p, Y, q, a, z, Q) on our own heap-allocated
// tetgenmesh instead of calling ::tetrahedralize(). TetGen 1.5.0 frees its memory pools and then
// throws an int; ::tetrahedralize()'s local tetgenmesh frees them a second time while unwinding
// and crashes the process. Here a failed mesh object is deliberately never deleted (its pools are
// already freed; the object itself is a few kilobytes). Vertices are never jettisoned, so the
// input vertices keep their indices; duplicates TetGen merged are reported instead.
void runTetgen(const std::string& command, tetgenio& in, tetgenio& out) {
  // exactinit() sets global predicate filters from this mesh's extent: one run at a time.
  static std::mutex running;
  const std::lock_guard<std::mutex> lock(running);

  tetgenbehavior b;
  std::vector<char> arg(command.begin(), command.end());
  arg.push_back('\0');
  if (!b.parse_commandline(arg.data()))
    throw std::runtime_error("tetrahedralize: TetGen rejected the switches " + command);

  StdoutCapture capture;
  auto* m = new tetgenmesh();
  try {
    m->b = &b;
    m->in = &in;
    m->initializepools();
    m->transfernodes();
    exactinit(b.verbose, b.noexact, b.nostaticfilter, m->xmax - m->xmin, m->ymax - m->ymin,
              m->zmax - m->zmin);
    clock_t timer;
    m->incrementaldelaunay(timer);
    m->meshsurface();
    if (b.nobisect) {
      m->recoverboundary(timer);
    } else {
      m->constraineddelaunay(timer);
    }
    m->carveholes();
    if (b.nobisect && m->subvertstack->objects > 0) m->suppresssteinerpoints();
    if (b.nobisect) m->recoverdelaunay();
    if (b.quality) m->delaunayrefinement();
    if (b.optlevel > 0) m->optimizemesh();
  } catch (int code) {
    const std::string said = capture.text();
    throw std::runtime_error(tetgenErrorMessage(code) + (said.empty() ? "" : " (" + said + ")"));
  }
  if (m->dupverts > 0) {
    const long merged = m->dupverts;
    delete m;
    throw std::invalid_argument(
        "tetrahedralize: vertices TetGen merged as closer than its tolerance: " +
        std::to_string(merged) + " (weld them first or remove tiny features)");
  }
  out.firstnumber = in.firstnumber;
  out.mesh_dim = 3;
  m->outnodes(&out);
  if (m->tetrahedrons->items > 0) m->outelements(&out);
  delete m;
}

// An all-surface tet spans the interior when its longest edge exceeds this many times the
// longest surface edge at its corners: the tets TetGen puts along a boundary edge or over a
// boundary triangle stay below (about sqrt(3/2) on a grid), tets across a thin part above.
constexpr double kSpanningRatio = 1.5;
// Rounds of Steiner points; one or two suffice on the shapes tried (a thin twisted bar).
constexpr int kInteriorRounds = 6;

// Centroids (#S by 3) of the tets (#T by 4) of X (#N by 3) with all four vertices among the
// first #V (the surface, faces F) that span the interior (kSpanningRatio).
Points spanningCentroids(const Points& X, const Tets& T, const Triangles& F, Eigen::Index nv) {
  std::vector<double> reach(nv, 0.0);  // longest surface edge at each surface vertex
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int a = 0; a < 3; ++a) {
      const int i = F(f, a), j = F(f, (a + 1) % 3);
      const double l = (X.row(i) - X.row(j)).norm();
      reach[i] = std::max(reach[i], l);
      reach[j] = std::max(reach[j], l);
    }
  std::vector<Vec3> centroids;
  for (Eigen::Index t = 0; t < T.rows(); ++t) {
    if ((T.row(t).array() >= nv).any()) continue;
    double longest = 0.0, local = 0.0;
    for (int a = 0; a < 4; ++a) {
      local = std::max(local, reach[T(t, a)]);
      for (int b = a + 1; b < 4; ++b)
        longest = std::max(longest, (X.row(T(t, a)) - X.row(T(t, b))).norm());
    }
    if (longest > kSpanningRatio * local)
      centroids.push_back(0.25 * (X.row(T(t, 0)) + X.row(T(t, 1)) + X.row(T(t, 2)) +
                                  X.row(T(t, 3))).transpose());
  }
  Points C(centroids.size(), 3);
  for (size_t i = 0; i < centroids.size(); ++i) C.row(i) = centroids[i].transpose();
  return C;
}

TetrahedralizeResult readOutput(const tetgenio& out, int num_surface_vertices) {
  if (out.numberoftetrahedra == 0 || out.numberofcorners != 4)
    throw std::runtime_error("tetrahedralize: TetGen produced no tetrahedra");
  TetrahedralizeResult r;
  r.vertices = Eigen::Map<const Points>(out.pointlist, out.numberofpoints, 3);
  r.tets = Eigen::Map<const Tets>(out.tetrahedronlist, out.numberoftetrahedra, 4);
  r.num_surface_vertices = num_surface_vertices;
  return r;
}

// The promise of the result: the input vertices first and in order, each used by a tet, and
// (when preserving the surface) no extra vertex on the boundary.
void checkOutput(const Points& V, const TetrahedralizeResult& r, bool preserve_surface) {
  const Eigen::Index nv = V.rows();
  if (r.vertices.rows() < nv || r.vertices.topRows(nv) != V)
    throw std::runtime_error("tetrahedralize: TetGen reordered or moved the input vertices");
  std::vector<char> used(r.vertices.rows());
  for (Eigen::Index i = 0; i < r.tets.size(); ++i) used[r.tets.data()[i]] = 1;
  const auto unused = std::count(used.begin(), used.begin() + nv, 0);
  if (unused > 0)
    throw std::invalid_argument("tetrahedralize: vertices outside the closed surface: " +
                                std::to_string(unused) + " (delete loose vertices first)");
  if (!preserve_surface) return;
  for (const meshing::BoundaryFace& f : meshing::boundaryFaces(r.tets))
    if (f.vertices[2] >= nv)
      throw std::runtime_error(
          "tetrahedralize: TetGen could not keep the surface without adding points on it "
          "(turn off preserve_surface)");
}

}  // namespace

std::string tetgenErrorMessage(int code) {
  const std::string prefix = "tetrahedralize: TetGen failed: ";
  switch (code) {
    case 1:
      return prefix + "out of memory (lower the quality or volume bounds)";
    case 2:
      return prefix + "internal error (try other quality or volume bounds)";
    case 3:
      return prefix + "the surface intersects itself";
    case 4:
      return prefix + "a very small input feature (vertices or faces almost touching)";
    case 5:
      return prefix + "two input faces are very close to each other";
    case 10:
      return prefix + "invalid input";
    default:
      return prefix + "error code " + std::to_string(code);
  }
}

TetrahedralizeResult tetrahedralize(const Points& V, const Triangles& F,
                                    const TetrahedralizeOptions& opt) {
  checkOptions(opt);
  const SurfaceReport report = checkSurface(V, F, opt.weld_tolerance, true);
  if (!report.ok()) throw std::invalid_argument(report.message());

  const std::string command = switches(V, opt);
  // TetGen from the surface plus points, the surface vertices first.
  const auto run = [&](const Points& points) {
    tetgenio in, out;
    fillInput(points, F, in);
    runTetgen(command, in, out);
    return readOutput(out, static_cast<int>(V.rows()));
  };
  TetrahedralizeResult r = run(V);
  // Rounds: TetGen again from the surface, the interior vertices it made, and a Steiner point
  // in each tet spanning the interior between surface vertices, until none is left.
  for (int round = 0; opt.interior_vertices && opt.preserve_surface && opt.quality > 0 &&
                      round < kInteriorRounds;
       ++round) {
    const Points extra = spanningCentroids(r.vertices, r.tets, F, V.rows());
    if (extra.rows() == 0) break;
    Points points(r.vertices.rows() + extra.rows(), 3);
    points << r.vertices, extra;
    r = run(points);
  }
  checkOutput(V, r, opt.preserve_surface);
  meshing::orientTetsPositively(r.vertices, r.tets);
  return r;
}

}  // namespace tetdeform
