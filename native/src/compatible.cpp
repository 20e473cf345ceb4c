#include "tetdeform/compatible.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <limits>
#include <map>
#include <stdexcept>
#include <utility>

#include "meshing/tet_boundary.h"
#include "meshing/union_find.h"
#include "tetdeform/surface_check.h"

namespace tetdeform {

namespace {

std::string shortNumber(double x) {
  char s[32];
  std::snprintf(s, sizeof s, "%.3g", x);
  return s;
}

// "N tets stay inverted (first: tet t with vertices a b c d)".
std::string invertedMessage(const TetMesh& mesh, const std::vector<int>& inverted) {
  const int t = inverted.front();
  std::string s = std::to_string(inverted.size()) + " tets stay inverted (first: tet " +
                  std::to_string(t) + " with vertices";
  for (int a = 0; a < 4; ++a) s += " " + std::to_string(mesh.tets()(t, a));
  return s + ")";
}

// Why the untangler found no flip-free placement, and what to do.
std::string untangleFailure(const TetMesh& mesh, const UntangleResult& u,
                            const UntangleOptions& opt) {
  if (u.stop == UntangleStop::HeldInverted)
    return invertedMessage(mesh, u.held_inverted) +
           ": all four vertices of each are on the surface, held where the target puts them, "
           "and there the tet is inverted or flat; only interior vertices move, so these tets "
           "have no flip-free fill: the mesh needs interior vertices there (tetrahedralize it "
           "again, which adds them across thick parts; a part too thin for them, where no "
           "volume bound adds any, needs a cage)";
  std::string why;
  if (u.stop == UntangleStop::Stagnated)
    why = "the untangler stagnated (no fewer inverted tets and no larger min det J in " +
          std::to_string(opt.patience) + " eps updates)";
  else if (u.stop == UntangleStop::OuterLimit)
    why = "the untangler reached max_outer (" + std::to_string(opt.max_outer) +
          " eps updates) while still improving: raise max_outer";
  else
    why = "the untangler reached its time limit (" + shortNumber(opt.max_seconds) +
          " s) while still improving";
  return invertedMessage(mesh, u.inverted) + " after " + std::to_string(u.outer) +
         " eps updates (min det J " + shortNumber(u.min_det) + "); " + why;
}

// The boundary of mesh facing out (#B by 3) when every vertex of it is given, i.e. the target
// surface the given vertices make; no rows otherwise.
Triangles targetSurface(const TetMesh& mesh, const std::vector<char>& given) {
  const Triangles F = meshing::outwardBoundary(mesh.tets());
  for (Eigen::Index i = 0; i < F.size(); ++i)
    if (!given[F.data()[i]]) return Triangles(0, 3);
  return F;
}

double volume6(const Points& X, const Triangles& F, Eigen::Index f) {
  return Vec3(X.row(F(f, 0))).dot(Vec3(X.row(F(f, 1))).cross(Vec3(X.row(F(f, 2)))));
}

// Why positive tets cannot fill the target surface F at X: a piece (tets connected through
// vertices) of it enclosing no positive volume (each encloses the sum of its tets' volumes, so
// positive tets need a positive one). Empty when every piece encloses some.
std::string insideOut(const TetMesh& mesh, const Triangles& F, const Points& X) {
  meshing::UnionFind pieces(mesh.numVertices());
  for (int t = 0; t < mesh.numTets(); ++t)
    for (int a = 1; a < 4; ++a) pieces.unite(mesh.tets()(t, 0), mesh.tets()(t, a));
  std::map<int, std::pair<double, double>> volumes;  // piece -> (6 x rest, 6 x target volume)
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    auto& [rest, target] = volumes[pieces.find(F(f, 0))];
    rest += volume6(mesh.rest(), F, f);
    target += volume6(X, F, f);
  }
  for (const auto& [piece, v] : volumes) {
    if (v.second > 0) continue;
    const std::string where =
        volumes.size() > 1 ? " (the piece through vertex " + std::to_string(piece) + ")" : "";
    return std::string("the target surface") + where +
           (v.second < 0 ? " is inside out (mirrored)" : " is flat") +
           ": it encloses a volume of " + shortNumber(v.second / 6) +
           " where the rest shape encloses " + shortNumber(v.first / 6);
  }
  return "";
}

// det J of every tet of mesh at X: the smallest, and the tets at or below zero.
double minDetJ(const TetMesh& mesh, const Points& X, std::vector<int>* inverted) {
  double min_det = std::numeric_limits<double>::infinity();
  for (int t = 0; t < mesh.numTets(); ++t) {
    const double det = (edgeMatrix(X, mesh.tets(), t) * mesh.restInverse(t)).determinant();
    min_det = std::min(min_det, det);
    if (inverted && det <= 0) inverted->push_back(t);
  }
  return min_det;
}

}  // namespace

const char* targetProblemName(TargetProblem problem) {
  switch (problem) {
    case TargetProblem::None:
      return "none";
    case TargetProblem::InsideOut:
      return "inside out";
    case TargetProblem::SelfIntersecting:
      return "self-intersecting";
  }
  return "unknown";
}

CompatibleResult compatibleState(const TetMesh& mesh, const std::vector<int>& vertices,
                                 const Points& targets, const CompatibleOptions& opt) {
  const auto t0 = std::chrono::steady_clock::now();
  if (targets.rows() != static_cast<Eigen::Index>(vertices.size()) || !targets.allFinite())
    throw std::invalid_argument("compatibleState: need one finite target per vertex");
  UntangleProblem problem;
  problem.mesh = &mesh;
  problem.metric = opt.metric;
  problem.fixed.assign(mesh.numVertices(), 0);
  Points start = mesh.rest();
  for (size_t i = 0; i < vertices.size(); ++i) {
    if (vertices[i] < 0 || vertices[i] >= mesh.numVertices())
      throw std::invalid_argument("compatibleState: vertex " + std::to_string(vertices[i]) +
                                  " out of range");
    problem.fixed[vertices[i]] = 1;
    start.row(vertices[i]) = targets.row(i);
  }
  CompatibleResult r;
  const Triangles surface = targetSurface(mesh, problem.fixed);
  if (surface.rows() > 0) {
    const std::string inside_out = insideOut(mesh, surface, start);
    if (!inside_out.empty()) {  // no placement of the interior can help: nothing is tried
      r.positions = start;
      r.min_det = minDetJ(mesh, start, &r.inverted);
      r.target_problem = TargetProblem::InsideOut;
      r.message = "no flip-free interior found for the target: " + inside_out;
      r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      return r;
    }
  }
  const UntangleResult u = untangle(problem, start, opt.untangle);
  r.positions = u.positions;
  r.iterations = u.iterations;
  r.min_det = u.min_det;
  r.inverted = u.inverted;
  r.untangle_stop = u.stop;
  r.held_inverted = u.held_inverted;
  if (!u.ok) {
    std::string why = untangleFailure(mesh, u, opt.untangle);
    // Where the surface passes through itself no interior fits, however many vertices the mesh
    // has: that is the cause to name, before what the untangler saw.
    const SurfaceReport crossing =
        surface.rows() > 0 ? checkSurface(start, surface) : SurfaceReport{};
    if (const int n = crossing.self_intersections; n > 0) {
      r.target_problem = TargetProblem::SelfIntersecting;
      why = "the target surface intersects itself: " + std::to_string(n) +
            (n == 1 ? " pair of its faces meets" : " pairs of its faces meet") + ", first " +
            crossing.firstIntersection() + "; " +
            (u.stop == UntangleStop::HeldInverted
                 ? invertedMessage(mesh, u.held_inverted) + " with all four vertices held"
                 : why);
    }
    r.message = "no flip-free interior found for the target: " + why;
  } else {
    Constraints c;
    c.addAnchors(vertices, u.positions);
    const SolveResult s = solve(Objective(mesh, opt.metric), c, u.positions, opt.solver);
    r.status = s.status;
    r.iterations += s.iterations;
    r.ok = s.status == Status::Converged || s.status == Status::IterationLimit ||
           s.status == Status::TimeLimit;
    if (r.ok) r.positions = s.positions;  // else keep the untangled (flip-free) positions
    if (!r.ok) r.message = std::string("the final minimisation failed: ") + statusName(s.status) +
                           (s.message.empty() ? "" : ", " + s.message);
    r.min_det = minDetJ(mesh, r.positions, nullptr);
  }
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

CompatibleResult fitCage(const TetMesh& cage, const std::vector<MeshPoint>& points,
                         const Points& targets, const CompatibleOptions& opt) {
  const auto t0 = std::chrono::steady_clock::now();
  if (points.empty() || targets.rows() != static_cast<Eigen::Index>(points.size()) ||
      !targets.allFinite())
    throw std::invalid_argument("fitCage: need one finite target per point, and some points");
  UntangleProblem problem;
  problem.mesh = &cage;
  problem.metric = opt.metric;
  problem.fixed.assign(cage.numVertices(), 0);
  problem.points = points;
  problem.targets = targets;
  problem.data_weight = opt.data_weight;
  UntangleOptions uo = opt.untangle;
  uo.stop_when_positive = false;  // fit to convergence, not just to the first positive state
  const UntangleResult u = untangle(problem, cage.rest(), uo);
  CompatibleResult r;
  r.positions = u.positions;
  r.ok = u.ok;
  r.status = u.ok ? Status::Converged : Status::Unreachable;
  r.iterations = u.iterations;
  r.min_det = u.min_det;
  r.inverted = u.inverted;
  r.untangle_stop = u.stop;
  if (!u.ok) r.message = "no flip-free cage fit found: " + untangleFailure(cage, u, uo);
  r.residual.resize(points.size(), 3);
  for (size_t p = 0; p < points.size(); ++p) {
    r.residual.row(p) = targets.row(p) - points[p].position(u.positions).transpose();
    r.max_residual = std::max(r.max_residual, r.residual.row(p).norm());
  }
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace tetdeform
