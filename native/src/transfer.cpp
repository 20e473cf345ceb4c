#include "tetdeform/transfer.h"

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <cmath>
#include <stdexcept>
#include <string>

#include "matrix3.h"
#include "tetdeform/interpolation.h"

namespace tetdeform {

namespace {

double rotationDegrees(const Mat3& G) {
  Mat3 R, S;
  polar(G, R, S);
  return Eigen::AngleAxisd(R).angle() * 180.0 / M_PI;
}

// Vertex v's weight in the rigid fit onto `reference`: its volume over (d_v^2 + eps^2), d_v how
// far the source carries it, eps 1e-3 of the volume-weighted RMS of d. A misfit then counts
// relative to the source's own motion there, so the vertices the source leaves in place hold
// the fit (a bent bar's fixed base stays). Weighted by volume alone, the target's differing
// bend was averaged against the source's everywhere: the base of a bar twice as thick moved by
// 0.08 of its length.
std::vector<double> fitWeights(const TetMesh& target, const Points& reference) {
  std::vector<double> w = vertexVolumes(target);
  const Eigen::VectorXd d2 = (reference - target.rest()).rowwise().squaredNorm();
  double moved = 0.0, volume = 0.0;
  for (int v = 0; v < target.numVertices(); ++v) moved += w[v] * d2[v], volume += w[v];
  if (!(moved > 0.0)) return w;  // the source did not move: every vertex alike
  const double eps2 = 1e-6 * moved / volume;
  for (int v = 0; v < target.numVertices(); ++v) w[v] /= d2[v] + eps2;
  return w;
}

}  // namespace

std::vector<Mat3> deformationGradients(const TetMesh& mesh, const Points& deformed) {
  if (deformed.rows() != mesh.numVertices())
    throw std::invalid_argument("deformationGradients: " + std::to_string(deformed.rows()) +
                                " positions for " + std::to_string(mesh.numVertices()) +
                                " vertices");
  std::vector<Mat3> G(mesh.numTets());
  for (int t = 0; t < mesh.numTets(); ++t) {
    G[t] = edgeMatrix(deformed, mesh.tets(), t) * mesh.restInverse(t);
    if (!(G[t].determinant() > 0.0))
      throw std::invalid_argument("the deformed source is not flip-free: tet " +
                                  std::to_string(t) + " is inverted or flat");
  }
  return G;
}

Mat3 partialGradient(const Mat3& G, double t) {
  Mat3 R, S;
  polar(G, R, S);
  const Eigen::AngleAxisd turn(R);
  const Mat3 partial_turn = Eigen::AngleAxisd(t * turn.angle(), turn.axis()).toRotationMatrix();
  return partial_turn * ((1.0 - t) * Mat3::Identity() + t * S);
}

SolveResult transfer(const TetMesh& target, const std::vector<Mat3>& G,
                     const std::vector<int>& anchors, const Points& reference,
                     const TransferOptions& opt) {
  if (static_cast<int>(G.size()) != target.numTets())
    throw std::invalid_argument("transfer: " + std::to_string(G.size()) + " gradients for " +
                                std::to_string(target.numTets()) + " target tets");
  if (anchors.empty() && reference.rows() != target.numVertices())
    throw std::invalid_argument("transfer: the reference must have one row per target vertex");
  double turn = 0.0;
  for (const Mat3& g : G) turn = std::max(turn, rotationDegrees(g));
  const int steps = std::max(1, static_cast<int>(std::ceil(turn / opt.max_step_degrees)));

  Points X = target.rest();
  SolveResult r;
  int iterations = 0, cg_iterations = 0;
  double seconds = 0.0;
  for (int k = 1; k <= steps; ++k) {
    std::vector<Mat3> U(G.size());
    for (size_t e = 0; e < G.size(); ++e) U[e] = partialGradient(G[e], double(k) / steps);
    const Objective objective(target, scaledDeformationTerms(target, U), opt.metric);
    Constraints c;
    if (anchors.empty())
      c.addCoordinatePins(rigidPins(X));
    else
      c.addAnchors(anchors, target.rest());
    r = solve(objective, c, X, opt.solver);
    iterations += r.iterations;
    cg_iterations += r.cg_iterations;
    seconds += r.total_seconds;
    const bool usable = r.status == Status::Converged || r.status == Status::IterationLimit ||
                        r.status == Status::TimeLimit;
    if (!usable) {
      r.message = "step " + std::to_string(k) + " of " + std::to_string(steps) + ": " + r.message;
      break;
    }
    X = r.positions;
  }
  if (anchors.empty() && r.status != Status::InvalidInput)
    alignRigidly(r.positions, {reference}, {1.0}, fitWeights(target, reference));
  r.iterations = iterations;
  r.cg_iterations = cg_iterations;
  r.total_seconds = seconds;
  return r;
}

}  // namespace tetdeform
