#include "tetdeform/surface_check.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "box_grid.h"
#include "geometry.h"
#include "union_find.h"

namespace tetdeform {

using meshing::BoxGrid;
using meshing::UnionFind;

namespace {

// Faces of area below this fraction of the squared bounding-box diagonal are degenerate
// (matches TetMesh's relative volume threshold).
constexpr double kDegenerateRelativeArea = 1e-14;

bool repeatsIndex(const Triangles& F, Eigen::Index f) {
  return F(f, 0) == F(f, 1) || F(f, 1) == F(f, 2) || F(f, 2) == F(f, 0);
}

// For each vertex the first vertex within tolerance of it, transitively (itself if none).
std::vector<int> firstWithinTolerance(const Points& V, double tolerance) {
  tolerance = std::max(0.0, tolerance);  // negative or NaN: exact duplicates only
  const int n = static_cast<int>(V.rows());
  const BoxGrid grid(V, V, tolerance);
  UnionFind sets(n);
  const Vec3 pad = Vec3::Constant(tolerance);
  for (int i = 0; i < n; ++i) {
    const Vec3 p = V.row(i);
    grid.forEachNear(p - pad, p + pad, [&](int j) {
      if (j < i && (V.row(j) - V.row(i)).norm() <= tolerance) sets.unite(i, j);
    });
  }
  std::vector<int> first(n);
  for (int i = 0; i < n; ++i) first[i] = sets.find(i);
  return first;
}

// For each face whether it repeats the vertices of an earlier face (in any order); counts them
// and names the first one's vertices. Faces repeating an index are degenerate, not duplicates.
std::vector<char> duplicateFaces(const Triangles& F, SurfaceReport& r) {
  std::vector<std::pair<std::array<int, 3>, int>> sorted;  // (sorted vertices, face)
  sorted.reserve(F.rows());
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    if (repeatsIndex(F, f)) continue;
    std::array<int, 3> v{F(f, 0), F(f, 1), F(f, 2)};
    std::sort(v.begin(), v.end());
    sorted.emplace_back(v, static_cast<int>(f));
  }
  std::sort(sorted.begin(), sorted.end());
  std::vector<char> duplicate(F.rows());
  for (size_t i = 1; i < sorted.size(); ++i)
    duplicate[sorted[i].second] = sorted[i].first == sorted[i - 1].first;
  int first = -1;
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    if (duplicate[f] && r.duplicate_faces++ == 0) first = static_cast<int>(f);
  if (first >= 0)
    for (int k = 0; k < 3; ++k) r.first_duplicate[k] = F(first, k);
  return duplicate;
}

// Counts edges with one face and edges with three or more (skipping the faces marked skip).
void countEdges(const Triangles& F, const std::vector<char>& skip, SurfaceReport& r) {
  std::vector<std::pair<int, int>> edges;
  edges.reserve(3 * F.rows());
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    if (skip[f] || repeatsIndex(F, f)) continue;
    for (int k = 0; k < 3; ++k) {
      const int a = F(f, k), b = F(f, (k + 1) % 3);
      edges.emplace_back(std::min(a, b), std::max(a, b));
    }
  }
  std::sort(edges.begin(), edges.end());
  for (size_t i = 0; i < edges.size();) {
    size_t j = i;
    while (j < edges.size() && edges[j] == edges[i]) ++j;
    r.boundary_edges += j - i == 1;
    r.nonmanifold_edges += j - i >= 3;
    i = j;
  }
}

// Counts vertices whose incident faces fall into several fans (groups of faces connected
// through edges at that vertex), e.g. two closed pieces sharing a single vertex.
void countNonmanifoldVertices(const Triangles& F, const std::vector<char>& skip,
                              SurfaceReport& r) {
  // A corner is (face, slot); corners of a vertex that share an edge belong to one fan.
  std::vector<std::tuple<int, int, int>> spokes;  // (vertex, other end of an edge, corner)
  spokes.reserve(6 * F.rows());
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    if (skip[f] || repeatsIndex(F, f)) continue;
    for (int k = 0; k < 3; ++k) {
      const int corner = static_cast<int>(3 * f + k);
      spokes.emplace_back(F(f, k), F(f, (k + 1) % 3), corner);
      spokes.emplace_back(F(f, k), F(f, (k + 2) % 3), corner);
    }
  }
  std::sort(spokes.begin(), spokes.end());
  UnionFind fans(static_cast<int>(3 * F.rows()));
  for (size_t i = 1; i < spokes.size(); ++i) {
    const auto& [v, w, corner] = spokes[i];
    const auto& [pv, pw, pcorner] = spokes[i - 1];
    if (v == pv && w == pw) fans.unite(corner, pcorner);
  }
  std::vector<std::pair<int, int>> vertex_fan;
  vertex_fan.reserve(spokes.size());
  for (const auto& [v, w, corner] : spokes) vertex_fan.emplace_back(v, fans.find(corner));
  std::sort(vertex_fan.begin(), vertex_fan.end());
  vertex_fan.erase(std::unique(vertex_fan.begin(), vertex_fan.end()), vertex_fan.end());
  for (size_t i = 1; i < vertex_fan.size(); ++i)
    r.nonmanifold_vertices += vertex_fan[i].first == vertex_fan[i - 1].first &&
                              (i < 2 || vertex_fan[i - 2].first != vertex_fan[i].first);
}

int countDegenerateFaces(const Points& V, const Triangles& F) {
  const double diag = (V.colwise().maxCoeff() - V.colwise().minCoeff()).norm();
  const double min_double_area = 2 * kDegenerateRelativeArea * diag * diag;
  int count = 0;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Vec3 a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
    count += repeatsIndex(F, f) || (b - a).cross(c - a).norm() <= min_double_area;
  }
  return count;
}

// Whether faces f and g of G (welded indices into P) meet where a surface's faces must not: off
// their shared vertex or edge, anywhere when they share nothing; faces on the same three
// vertices always overlap.
bool facesIntersect(const Points& P, const Triangles& G, int f, int g) {
  auto onOther = [&G](int face, int other, int k) {
    return G(face, k) == G(other, 0) || G(face, k) == G(other, 1) || G(face, k) == G(other, 2);
  };
  // The corners of f and of g, the shared ones first (the same in both), then their own.
  std::array<int, 3> fc{}, gc{};
  int shared = 0;
  for (int k = 0; k < 3; ++k)
    if (onOther(f, g, k)) {
      fc[shared] = gc[shared] = G(f, k);
      ++shared;
    }
  for (int k = 0, i = shared, j = shared; k < 3; ++k) {
    if (!onOther(f, g, k)) fc[i++] = G(f, k);
    if (!onOther(g, f, k)) gc[j++] = G(g, k);
  }
  auto p = [&P](int v) -> Vec3 { return P.row(v); };
  switch (shared) {
    case 0:
      return meshing::trianglesIntersect(p(fc[0]), p(fc[1]), p(fc[2]), p(gc[0]), p(gc[1]),
                                         p(gc[2]));
    case 1:
      return meshing::vertexNeighboursIntersect(p(fc[0]), p(fc[1]), p(fc[2]), p(gc[1]), p(gc[2]));
    case 2:
      return meshing::edgeNeighboursOverlap(p(fc[0]), p(fc[1]), p(fc[2]), p(gc[2]));
    default:
      return true;
  }
}

// Pairs of faces that intersect (facesIntersect), as (lower, higher) face indices in order.
// Vertices are welded by `first` first, so faces meeting at duplicated vertices share them.
// Faces that weld to a repeated index are degenerate, reported as such and skipped here, as
// are the faces marked duplicate.
std::vector<std::array<int, 2>> selfIntersections(const Points& V, const Triangles& F,
                                                  const std::vector<int>& first,
                                                  const std::vector<char>& duplicate) {
  // A power-of-two scale changes no orientation sign and keeps the exact predicates' products
  // of coordinates away from overflow and underflow, whatever the surface's size.
  int exponent;
  std::frexp(V.cwiseAbs().maxCoeff(), &exponent);
  const Points P = V.unaryExpr([exponent](double x) { return std::ldexp(x, -exponent); });
  const Eigen::Index nf = F.rows();
  Triangles G(nf, 3);
  Points lo(nf, 3), hi(nf, 3);
  std::vector<char> skip(nf);
  for (Eigen::Index f = 0; f < nf; ++f) {
    for (int k = 0; k < 3; ++k) G(f, k) = first[F(f, k)];
    skip[f] = duplicate[f] || repeatsIndex(G, f);
    const Vec3 a = P.row(G(f, 0)), b = P.row(G(f, 1)), c = P.row(G(f, 2));
    lo.row(f) = a.cwiseMin(b).cwiseMin(c);
    hi.row(f) = a.cwiseMax(b).cwiseMax(c);
  }
  const BoxGrid grid(lo, hi, BoxGrid::fitCellSize(lo, hi));

  auto boxesOverlap = [&lo, &hi](int f, int g) {
    return (lo.row(f).array() <= hi.row(g).array()).all() &&
           (lo.row(g).array() <= hi.row(f).array()).all();
  };
  // A pair sharing several cells is tested only in the lowest cell both boxes reach.
  std::vector<BoxGrid::Cell> low_cell(nf);
  for (Eigen::Index f = 0; f < nf; ++f) low_cell[f] = grid.cellOf(lo.row(f));
  auto lowestSharedCell = [&low_cell](int f, int g) {
    const BoxGrid::Cell &a = low_cell[f], &b = low_cell[g];
    return BoxGrid::Cell{std::max(a[0], b[0]), std::max(a[1], b[1]), std::max(a[2], b[2])};
  };

  std::vector<std::array<int, 2>> pairs;
#pragma omp parallel
  {
    std::vector<std::array<int, 2>> found;
#pragma omp for schedule(dynamic, 64) nowait
    for (int c = 0; c < grid.numOccupied(); ++c) {
      const BoxGrid::Cell cell = grid.occupiedCell(c);
      for (const int* i = grid.begin(c); i != grid.end(c); ++i) {
        if (skip[*i]) continue;
        for (const int* j = i + 1; j != grid.end(c); ++j) {
          const int f = *i, g = *j;
          if (!skip[g] && boxesOverlap(f, g) && lowestSharedCell(f, g) == cell &&
              facesIntersect(P, G, f, g))
            found.push_back({std::min(f, g), std::max(f, g)});
        }
      }
    }
#pragma omp critical
    pairs.insert(pairs.end(), found.begin(), found.end());
  }
  std::sort(pairs.begin(), pairs.end());
  return pairs;
}

// "1 boundary edge" / "12 boundary edges".
std::string counted(int n, const std::string& singular, const std::string& plural) {
  return std::to_string(n) + " " + (n == 1 ? singular : plural);
}

// "3 7 9": n numbers separated by spaces.
std::string joined(const int* numbers, int n) {
  std::string out = std::to_string(numbers[0]);
  for (int i = 1; i < n; ++i) out += " " + std::to_string(numbers[i]);
  return out;
}

}  // namespace

bool SurfaceReport::closedManifold() const {
  return faces > 0 && bad_indices == 0 && boundary_edges == 0 && nonmanifold_edges == 0 &&
         nonmanifold_vertices == 0 && duplicate_faces == 0;
}

bool SurfaceReport::ok() const {
  return closedManifold() && nonfinite_vertices == 0 && degenerate_faces == 0 &&
         duplicate_vertices == 0 && self_intersections == 0;
}

std::string SurfaceReport::firstIntersection() const {
  return "the triangles through vertices " + joined(first_intersection.data(), 3) + " and " +
         joined(first_intersection.data() + 3, 3);
}

std::string SurfaceReport::message() const {
  std::vector<std::string> problems;
  if (faces == 0) problems.push_back("surface has no faces");
  if (bad_indices > 0)
    problems.push_back(counted(bad_indices, "face index", "face indices") + " out of range for " +
                       counted(vertices, "vertex", "vertices"));
  if (nonfinite_vertices > 0)
    problems.push_back(counted(nonfinite_vertices, "vertex has", "vertices have") +
                       " non-finite coordinates");
  if (boundary_edges > 0)
    problems.push_back(
        "surface is not closed: " + counted(boundary_edges, "boundary edge", "boundary edges") +
        " (use a cage for open meshes)");
  if (nonmanifold_edges > 0)
    problems.push_back(counted(nonmanifold_edges, "non-manifold edge", "non-manifold edges") +
                       " (shared by three or more faces)");
  if (nonmanifold_vertices > 0)
    problems.push_back(
        counted(nonmanifold_vertices, "non-manifold vertex", "non-manifold vertices") +
        " (pieces touching at a single vertex)");
  if (duplicate_faces > 0)
    problems.push_back(counted(duplicate_faces, "duplicate face", "duplicate faces") +
                       " (on the same vertices as another face, first: vertices " +
                       joined(first_duplicate.data(), 3) + "; delete " +
                       (duplicate_faces == 1 ? "it)" : "them)"));
  if (degenerate_faces > 0)
    problems.push_back(counted(degenerate_faces, "degenerate face", "degenerate faces") +
                       " (zero area or a repeated vertex)");
  if (duplicate_vertices > 0) {
    std::ostringstream within;
    if (weld_tolerance > 0) within << " within " << weld_tolerance;
    problems.push_back(counted(duplicate_vertices, "duplicate vertex", "duplicate vertices") +
                       within.str() + " (weld them first)");
  }
  if (self_intersections > 0)
    problems.push_back(counted(self_intersections, "pair", "pairs") +
                       " of self-intersecting faces (first: " + firstIntersection() + ")");
  if (problems.empty()) return "surface is ok";
  std::string out = problems[0];
  for (size_t i = 1; i < problems.size(); ++i) out += "; " + problems[i];
  return out;
}

SurfaceReport checkSurface(const Points& V, const Triangles& F, double weld_tolerance,
                           bool check_self_intersections) {
  SurfaceReport r;
  r.vertices = static_cast<int>(V.rows());
  r.faces = static_cast<int>(F.rows());
  r.weld_tolerance = weld_tolerance;
  r.bad_indices = static_cast<int>((F.array() < 0 || F.array() >= V.rows()).count());
  for (Eigen::Index i = 0; i < V.rows(); ++i) r.nonfinite_vertices += !V.row(i).allFinite();
  // Everything below indexes V through F or measures V.
  if (r.faces == 0 || r.bad_indices > 0 || r.nonfinite_vertices > 0) return r;

  const std::vector<char> duplicate = duplicateFaces(F, r);
  countEdges(F, duplicate, r);
  countNonmanifoldVertices(F, duplicate, r);
  r.degenerate_faces = countDegenerateFaces(V, F);
  const std::vector<int> first = firstWithinTolerance(V, weld_tolerance);
  for (int i = 0; i < r.vertices; ++i) r.duplicate_vertices += first[i] != i;
  if (check_self_intersections) {
    r.intersecting_faces = selfIntersections(V, F, first, duplicate);
    r.self_intersections = static_cast<int>(r.intersecting_faces.size());
    if (r.self_intersections > 0)
      for (int k = 0; k < 6; ++k)
        r.first_intersection[k] = F(r.intersecting_faces[0][k / 3], k % 3);
  }
  return r;
}

Welded weldVertices(const Points& V, const Triangles& F, double tolerance) {
  if (!V.allFinite()) throw std::invalid_argument("weldVertices: non-finite vertex coordinates");
  if ((F.array() < 0 || F.array() >= V.rows()).any())
    throw std::invalid_argument("weldVertices: face index out of range");
  const std::vector<int> first = firstWithinTolerance(V, tolerance);
  Welded w;
  w.map.resize(V.rows());
  int kept = 0;
  for (Eigen::Index i = 0; i < V.rows(); ++i) w.map[i] = first[i] == i ? kept++ : w.map[first[i]];
  w.V.resize(kept, 3);
  for (Eigen::Index i = 0; i < V.rows(); ++i)
    if (first[i] == i) w.V.row(w.map[i]) = V.row(i);
  w.F.resize(F.rows(), 3);
  int faces = 0;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    for (int k = 0; k < 3; ++k) w.F(faces, k) = w.map[F(f, k)];
    faces += !repeatsIndex(w.F, faces);
  }
  w.F.conservativeResize(faces, 3);
  return w;
}

}  // namespace tetdeform
