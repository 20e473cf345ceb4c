#include "tetdeform/untangle.h"

#include <chrono>
#include <cmath>
#include <deque>
#include <limits>
#include <stdexcept>

#include "assembly.h"
#include "parallel.h"

namespace tetdeform {

double regularizedDeterminant(double D, double eps) {
  const double s = std::sqrt(eps * eps + D * D);
  return D >= 0.0 ? 0.5 * (D + s) : 0.5 * eps * eps / (s - D);
}

double regularizedEnergy(Metric m, const Mat3& J, double eps, Mat3* P) {
  if (!hasBarrier(m))
    throw std::invalid_argument(std::string("untangling needs a barrier metric (lsd or imr), got ") +
                                metricName(m));
  const double D = J.determinant(), I2 = J.squaredNorm();
  const double c = regularizedDeterminant(D, eps);
  double f, f2, fc;  // f(I2, c) and its partial derivatives
  if (m == Metric::LSD) {
    const double a = 1.0 / c, b = std::cbrt(a);
    f = I2 * (a + b) / 6.0;
    f2 = (a + b) / 6.0;
    fc = -I2 * (a * a + b * a / 3.0) / 6.0;
  } else {
    const double p = std::pow(c, -2.0 / 3.0);
    f = I2 * p / 3.0;
    f2 = p / 3.0;
    fc = -2.0 / 9.0 * I2 * p / c;
  }
  if (P) {
    const double s = std::sqrt(eps * eps + D * D);
    // dchi/dD = (1 + D/s)/2, written (s + D)/(2s) = eps^2 / (2 s (s - D)) for D < 0.
    const double dchi = D >= 0.0 ? 0.5 * (1.0 + D / s) : 0.5 * eps * eps / (s * (s - D));
    Mat3 cof;  // d det J / dJ
    cof.col(0) = J.col(1).cross(J.col(2));
    cof.col(1) = J.col(2).cross(J.col(0));
    cof.col(2) = J.col(0).cross(J.col(1));
    *P = 2.0 * f2 * J + fc * dchi * cof;
  }
  return f;
}

double UntangleProblem::energy(const Points& X, double eps, Points* G) const {
  const Tets& tets = mesh->tets();
  const int nt = mesh->numTets();
  const double total = mesh->totalRestVolume();
  std::vector<Eigen::Matrix<double, 3, 4>> ge(G ? nt : 0);
  double E = 0.0;
#pragma omp parallel for reduction(+ : E) schedule(static) if (nt >= kParallelMinimum)
  for (int t = 0; t < nt; ++t) {
    const Mat3& B = mesh->restInverse(t);
    const Mat3 J = edgeMatrix(X, tets, t) * B;
    const double w = mesh->restVolume(t) / total;
    Mat3 P;
    E += w * regularizedEnergy(metric, J, eps, G ? &P : nullptr);
    if (G) ge[t].noalias() = w * P * vertexMap(B).transpose();
  }
  if (G) {
    G->setZero(X.rows(), 3);
    for (int t = 0; t < nt; ++t)
      for (int a = 0; a < 4; ++a) G->row(tets(t, a)) += ge[t].col(a).transpose();
  }
  if (!points.empty()) {
    const Vec3 extent = mesh->rest().colwise().maxCoeff() - mesh->rest().colwise().minCoeff();
    const double scale = data_weight / (points.size() * extent.squaredNorm());
    for (size_t p = 0; p < points.size(); ++p) {
      const Vec3 r = points[p].position(X) - targets.row(p).transpose();
      E += scale * r.squaredNorm();
      if (G)
        for (int k = 0; k < 4; ++k)
          if (points[p].vertex[k] >= 0)
            G->row(points[p].vertex[k]) += 2.0 * scale * points[p].weight[k] * r.transpose();
    }
  }
  if (G)
    for (int v = 0; v < X.rows(); ++v)
      if (fixed[v]) G->row(v).setZero();
  return E;
}

namespace {

double minDeterminant(const TetMesh& mesh, const Points& X, std::vector<int>* below,
                      double threshold) {
  double m = std::numeric_limits<double>::infinity();
  for (int t = 0; t < mesh.numTets(); ++t) {
    const double d = (edgeMatrix(X, mesh.tets(), t) * mesh.restInverse(t)).determinant();
    m = std::min(m, d);
    if (below && d <= threshold) below->push_back(t);
  }
  return m;
}

using Vec = Eigen::VectorXd;
Eigen::Map<Vec> flat(Points& X) { return Eigen::Map<Vec>(X.data(), X.size()); }

using Clock = std::chrono::steady_clock;

// L-BFGS (two-loop recursion, Armijo backtracking) on problem.energy at fixed eps, until it
// converges, max_inner iterations or the deadline.
int minimise(const UntangleProblem& problem, Points& X, double eps, const UntangleOptions& opt,
             Clock::time_point deadline) {
  Points G, Gn, Xn;
  double E = problem.energy(X, eps, &G);
  const double g0 = std::max(flat(G).norm(), 1e-300);
  std::deque<std::pair<Vec, Vec>> memory;  // (s, y)
  const Vec3 extent = problem.mesh->rest().colwise().maxCoeff() -
                      problem.mesh->rest().colwise().minCoeff();
  int it = 0;
  for (; it < opt.max_inner && Clock::now() < deadline; ++it) {
    Vec q = flat(G);
    std::vector<double> alpha(memory.size());
    for (int i = static_cast<int>(memory.size()) - 1; i >= 0; --i) {
      alpha[i] = memory[i].first.dot(q) / memory[i].second.dot(memory[i].first);
      q -= alpha[i] * memory[i].second;
    }
    if (memory.empty()) {  // first step: at most a hundredth of the bounding box
      q *= 0.01 * extent.norm() / std::max(q.cwiseAbs().maxCoeff(), 1e-300);
    } else {
      const auto& [s, y] = memory.back();
      q *= s.dot(y) / y.dot(y);
    }
    for (size_t i = 0; i < memory.size(); ++i) {
      const double beta = memory[i].second.dot(q) / memory[i].second.dot(memory[i].first);
      q += (alpha[i] - beta) * memory[i].first;
    }
    const Vec d = -q;
    const double slope = flat(G).dot(d);
    if (!(slope < 0.0)) {  // not a descent direction: forget the history
      memory.clear();
      continue;
    }
    double step = 1.0, En = 0.0;
    for (int b = 0; b < 40; ++b, step *= 0.5) {
      Xn = X;
      flat(Xn) += step * d;
      En = problem.energy(Xn, eps, &Gn);
      if (std::isfinite(En) && En <= E + 1e-4 * step * slope) break;
    }
    if (!(En <= E + 1e-4 * step * slope)) break;  // no decrease left
    Vec s = flat(Xn) - flat(X), y = flat(Gn) - flat(G);
    if (s.dot(y) > 1e-12 * s.norm() * y.norm()) {
      memory.emplace_back(std::move(s), std::move(y));
      if (static_cast<int>(memory.size()) > opt.history) memory.pop_front();
    }
    const double decrease = E - En;
    X.swap(Xn);
    G.swap(Gn);
    E = En;
    if (flat(G).norm() <= 1e-7 * g0 || decrease <= 1e-12 * std::abs(E)) {
      ++it;
      break;
    }
  }
  return it;
}

// Tets whose four vertices are all fixed and which are inverted or flat in X: the free vertices
// cannot change them.
std::vector<int> heldInverted(const UntangleProblem& problem, const Points& X, double threshold) {
  const TetMesh& mesh = *problem.mesh;
  std::vector<int> held;
  for (int t = 0; t < mesh.numTets(); ++t) {
    bool all_fixed = true;
    for (int a = 0; a < 4; ++a) all_fixed = all_fixed && problem.fixed[mesh.tets()(t, a)];
    if (all_fixed && (edgeMatrix(X, mesh.tets(), t) * mesh.restInverse(t)).determinant() <= threshold)
      held.push_back(t);
  }
  return held;
}

}  // namespace

const char* untangleStopName(UntangleStop stop) {
  switch (stop) {
    case UntangleStop::Positive:
      return "positive";
    case UntangleStop::Converged:
      return "converged";
    case UntangleStop::Stagnated:
      return "stagnated";
    case UntangleStop::HeldInverted:
      return "held tets inverted";
    case UntangleStop::OuterLimit:
      return "eps update limit";
    case UntangleStop::TimeLimit:
      return "time limit";
  }
  return "unknown";
}

UntangleResult untangle(const UntangleProblem& problem, const Points& start,
                        const UntangleOptions& opt) {
  const auto t0 = Clock::now();
  const auto deadline = t0 + std::chrono::duration_cast<Clock::duration>(
                                 std::chrono::duration<double>(opt.max_seconds));
  const TetMesh& mesh = *problem.mesh;
  if (start.rows() != mesh.numVertices() || !start.allFinite())
    throw std::invalid_argument("untangle: the start must be #V by 3 finite positions");
  if (static_cast<int>(problem.fixed.size()) != mesh.numVertices())
    throw std::invalid_argument("untangle: need one fixed flag per vertex");
  if (static_cast<Eigen::Index>(problem.points.size()) != problem.targets.rows())
    throw std::invalid_argument("untangle: one target per data point");
  if (opt.max_outer < 1 || opt.max_inner < 1 || opt.patience < 1 || !(opt.max_seconds > 0))
    throw std::invalid_argument("untangle: max_outer, max_inner, patience and max_seconds must "
                                "be positive");
  regularizedEnergy(problem.metric, Mat3::Identity(), 1.0);  // rejects a metric without barrier

  UntangleResult r;
  r.positions = start;
  r.held_inverted = heldInverted(problem, start, opt.min_det);
  std::vector<int> below;
  double D = minDeterminant(mesh, r.positions, &below, opt.min_det);
  if (!r.held_inverted.empty()) {
    r.stop = UntangleStop::HeldInverted;
  } else {
    // Garanzha et al.'s schedule: eps follows the smallest chi, shrinking as the energy stalls.
    double eps = D > opt.min_det ? 1e-3 * D : std::max(1.0, -2.0 * D);
    double E_prev = problem.energy(r.positions, eps);
    // Progress while tets are inverted: fewer of them, or the smallest det J up by 0.1%. The
    // eps schedule can need hundreds of updates to lift a deep fold (a part twisted by a full
    // turn), each cheap, so a fixed small count gives up on targets that do have a fill.
    size_t fewest = below.size();
    double best_D = D;
    int idle = 0;
    for (r.outer = 0;; ++r.outer) {
      if (opt.stop_when_positive && D > opt.min_det && problem.points.empty()) {
        r.stop = UntangleStop::Positive;
        break;
      }
      if (idle >= opt.patience) {
        r.stop = UntangleStop::Stagnated;
        break;
      }
      if (r.outer >= opt.max_outer || Clock::now() >= deadline) {
        r.stop = r.outer >= opt.max_outer ? UntangleStop::OuterLimit : UntangleStop::TimeLimit;
        break;
      }
      r.iterations += minimise(problem, r.positions, eps, opt, deadline);
      const double E = problem.energy(r.positions, eps);
      below.clear();
      D = minDeterminant(mesh, r.positions, &below, opt.min_det);
      const double sigma = std::max(1.0 - E / E_prev, 0.1);
      const double mu = (1.0 - sigma) * regularizedDeterminant(D, eps);
      const bool stalled = std::abs(E_prev - E) <= 1e-6 * std::abs(E);
      eps = D < mu ? 2.0 * std::sqrt(mu * (mu - D)) : 1e-3 * std::max(D, 1e-12);
      if (D > opt.min_det && (stalled || opt.stop_when_positive)) {
        ++r.outer;
        r.stop = opt.stop_when_positive ? UntangleStop::Positive : UntangleStop::Converged;
        break;
      }
      // Once positive (a fit run to convergence), progress is the energy still decreasing.
      const bool progress =
          D > opt.min_det || below.size() < fewest || D > best_D + 1e-3 * std::abs(best_D);
      idle = progress ? 0 : idle + 1;
      fewest = std::min(fewest, below.size());
      best_D = std::max(best_D, D);
      E_prev = problem.energy(r.positions, eps);
    }
    r.eps = eps;
  }
  r.min_det = minDeterminant(mesh, r.positions, &r.inverted, opt.min_det);
  r.ok = r.inverted.empty();
  r.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  return r;
}

}  // namespace tetdeform
