#include "tetdeform/compatible.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <limits>
#include <stdexcept>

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
           "again, which adds them across thin parts, or with a smaller volume bound)";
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

}  // namespace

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
  const UntangleResult u = untangle(problem, start, opt.untangle);
  CompatibleResult r;
  r.positions = u.positions;
  r.iterations = u.iterations;
  r.min_det = u.min_det;
  r.inverted = u.inverted;
  r.untangle_stop = u.stop;
  r.held_inverted = u.held_inverted;
  if (!u.ok) {
    r.message = "no flip-free interior found for the target: " + untangleFailure(mesh, u, opt.untangle);
    if (u.stop == UntangleStop::Stagnated)
      r.message += "; does the target surface intersect itself there?";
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
    r.min_det = std::numeric_limits<double>::infinity();
    for (int t = 0; t < mesh.numTets(); ++t)
      r.min_det = std::min(
          r.min_det, (edgeMatrix(r.positions, mesh.tets(), t) * mesh.restInverse(t)).determinant());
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
