#include "tetdeform/solver.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <optional>
#include <stdexcept>
#include <tuple>
#include <vector>

#include "assembly.h"
#include "constraint_system.h"
#include "linear_solver.h"
#include "parallel.h"
#include "tetdeform/flip_bound.h"
#include "tetdeform/metrics.h"

namespace tetdeform {

const char* statusName(Status s) {
  switch (s) {
    case Status::Converged:
      return "converged";
    case Status::IterationLimit:
      return "iteration_limit";
    case Status::TimeLimit:
      return "time_limit";
    case Status::Unreachable:
      return "unreachable";
    case Status::Cancelled:
      return "cancelled";
    case Status::InvalidInput:
      return "invalid_input";
  }
  return "?";
}

SolverMode solverModeFromName(const std::string& name) {
  if (name == "newton") return SolverMode::ProjectedNewton;
  if (name == "paper") return SolverMode::Paper;
  throw std::invalid_argument("unknown solver mode '" + name + "' (expected newton or paper)");
}

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

Points step(const Points& X, const Eigen::VectorXd& d, double alpha) {
  Points Y = X;
  Eigen::Map<Eigen::VectorXd>(Y.data(), Y.size()) += alpha * d;
  return Y;
}

Points asPoints(const Eigen::VectorXd& d) {
  return Eigen::Map<const Points>(d.data(), d.size() / 3, 3);
}

// Tets of X that are inverted or flat: det J <= kDetEpsilon, where barrier metrics are +inf.
int flatTets(const TetMesh& mesh, const Points& X) {
  int flat = 0;
  const int nt = mesh.numTets();
#pragma omp parallel for reduction(+ : flat) schedule(static) if (nt >= kParallelMinimum)
  for (int t = 0; t < nt; ++t)
    flat += !(edgeMatrix(X, mesh.tets(), t).determinant() * mesh.restInverse(t).determinant() >
              kDetEpsilon);
  return flat;
}

// The weights move on their plane sum w = const, where the blend sum w_i S_i is an affine one
// (learningStartWeights sum to 1; docs/learning.md, "Affine blend"): along w itself the blend
// only scales every tet's target, which LSD follows with the body's volume. The derivatives are
// taken to the steps with sum dw = 0 (P = I - u u^T, u the plane's unit normal), and u gets a
// curvature of its own, so the bordered system stays definite and its solution has no part
// along u (nothing couples to it and its right-hand side is zero).
void keepWeightSum(BlendDerivatives& b) {
  const Eigen::Index n = b.gradient.size();
  const Eigen::VectorXd u = Eigen::VectorXd::Constant(n, 1.0 / std::sqrt(static_cast<double>(n)));
  b.gradient -= u * u.dot(b.gradient);
  if (b.ww.size() == 0) return;
  const Eigen::MatrixXd P = Eigen::MatrixXd::Identity(n, n) - u * u.transpose();
  const double curvature = b.ww.trace() > 0.0 ? b.ww.trace() / n : 1.0;
  b.xw = b.xw * P;
  b.ww = P * b.ww * P + curvature * u * u.transpose();
}

// Checks the start and reports the first problem, or "" when it is usable.
std::string checkStart(const Objective& obj, const Points& start) {
  const TetMesh& mesh = obj.mesh();
  if (start.rows() != mesh.numVertices())
    return "start has " + std::to_string(start.rows()) + " vertices, the mesh " +
           std::to_string(mesh.numVertices());
  if (!start.allFinite()) return "start positions are not all finite";
  if (const int flat = flatTets(mesh, start))
    return "start has " + std::to_string(flat) + " inverted or flat tets";
  if (!std::isfinite(obj.energy(start))) return "start energy is infinite";
  return "";
}

// Z^T H Z for a fixed pattern of H: the reduced pattern and, per reduced entry, the weighted H
// entries it sums are found once; each Newton step is then one sparse product on H's values
// instead of two sparse-sparse products and a symmetric expansion (0.15 s per step on a 25k-tet
// cage, where the values map costs milliseconds).
class ReducedProduct {
 public:
  // H stores both triangles (lower = false) or the lower one, and the result does the same.
  const SparseMatrix& compute(const SparseMatrix& H, const SparseMatrix& Z, bool lower) {
    if (map_.cols() != H.nonZeros() || reduced_.cols() != Z.cols()) build(H, Z, lower);
    Eigen::Map<Eigen::VectorXd>(reduced_.valuePtr(), reduced_.nonZeros()) =
        map_ * Eigen::Map<const Eigen::VectorXd>(H.valuePtr(), H.nonZeros());
    return reduced_;
  }

 private:
  // Reduced column b sums Z(j, b) * Z(i, a) * H(i, j) over the columns j in Z's column b and the
  // rows a of Z's row i: built column by column, each column's few entries sorted on their own.
  void build(const SparseMatrix& H, const SparseMatrix& Z, bool lower) {
    // Both triangles, each value the index of the stored H entry it comes from.
    SparseMatrix source = H;
    for (int k = 0; k < source.nonZeros(); ++k) source.valuePtr()[k] = k;
    if (lower) source = SparseMatrix(source.selfadjointView<Eigen::Lower>());
    const Eigen::SparseMatrix<double, Eigen::RowMajor, int> Zr = Z;
    const int n = static_cast<int>(Z.cols());
    std::vector<int> outer(1, 0), inner, map_outer(1, 0), map_inner;
    std::vector<double> map_value;
    const size_t expected = source.nonZeros() + 2 * (Z.nonZeros() - Z.cols());
    inner.reserve(expected);
    map_outer.reserve(expected + 1);
    map_inner.reserve(expected);
    map_value.reserve(expected);
    std::vector<std::tuple<int, int, double>> column;  // (reduced row, H entry, weight)
    for (int b = 0; b < n; ++b) {
      column.clear();
      for (SparseMatrix::InnerIterator zj(Z, b); zj; ++zj)
        for (SparseMatrix::InnerIterator h(source, zj.row()); h; ++h)
          for (decltype(Zr)::InnerIterator zi(Zr, h.row()); zi; ++zi)
            if (!lower || zi.col() >= b)
              column.emplace_back(zi.col(), static_cast<int>(h.value()), zi.value() * zj.value());
      std::sort(column.begin(), column.end());
      for (size_t e = 0; e < column.size(); ++e) {
        if (e == 0 || std::get<0>(column[e]) != std::get<0>(column[e - 1])) {
          inner.push_back(std::get<0>(column[e]));
          map_outer.push_back(map_outer.back());
        }
        map_inner.push_back(std::get<1>(column[e]));
        map_value.push_back(std::get<2>(column[e]));
        ++map_outer.back();
      }
      outer.push_back(static_cast<int>(inner.size()));
    }
    fill(reduced_, n, n, outer, inner, std::vector<double>(inner.size(), 0.0));
    fill(map_, static_cast<int>(inner.size()), static_cast<int>(H.nonZeros()), map_outer, map_inner,
         map_value);
  }

  template <class Matrix>
  static void fill(Matrix& m, int rows, int cols, const std::vector<int>& outer,
                   const std::vector<int>& inner, const std::vector<double>& value) {
    m.resize(rows, cols);
    m.resizeNonZeros(static_cast<Eigen::Index>(inner.size()));
    std::copy(outer.begin(), outer.end(), m.outerIndexPtr());
    std::copy(inner.begin(), inner.end(), m.innerIndexPtr());
    std::copy(value.begin(), value.end(), m.valuePtr());
  }

  SparseMatrix reduced_;
  Eigen::SparseMatrix<double, Eigen::RowMajor, int> map_;  // reduced values from H's values
};

// One Newton problem: the assembled system, restricted to the unknowns the constraints leave.
class NewtonSystem {
 public:
  NewtonSystem(const Objective& obj, const ConstraintSystem& cs, LinearSolverBase& linear)
      : cs_(cs), linear_(linear), assembler_(obj, cs.fixed(), linear.needsFull()) {
    if (cs.needsBasis()) return;  // Z leaves pinned coordinates out
    for (size_t i = 0; i < cs.pinned().size(); ++i)
      if (cs.pinned()[i] && !cs.fixed()[i / 3]) pinned_.push_back(static_cast<int>(i));
    if (pinned_.empty()) return;
    std::vector<char> pin(cs.pinned().size(), 0);
    for (int i : pinned_) pin[i] = 1;
    const SparseMatrix& H = assembler_.hessian();  // the pattern, fixed from here on
    for (int c = 0; c < H.outerSize(); ++c)
      for (int k = H.outerIndexPtr()[c]; k < H.outerIndexPtr()[c + 1]; ++k) {
        const int r = H.innerIndexPtr()[k];
        if (r == c && pin[c]) pinned_diagonal_.push_back(k);
        else if (pin[r] || pin[c]) pinned_offsets_.push_back(k);
      }
  }

  // Energy, gradient g (fixed rows zero) and Hessian at X; hdx = H * dx for the predictor.
  // Once the handles are in place dx is zero: then H dx is too, and is not computed per tet.
  // With blend, the weight derivatives as well.
  double evaluate(const Points& X, HessianKind kind, const Eigen::VectorXd& dx, Eigen::VectorXd& g,
                  Eigen::VectorXd& hdx, BlendDerivatives* blend) {
    const double E = dx.isZero(0.0) ? assembler_.evaluate(X, &g, kind, nullptr, nullptr, blend)
                                     : assembler_.evaluate(X, &g, kind, &dx, &hdx, blend);
    if (dx.isZero(0.0)) hdx.setZero(dx.size());
    for (int i : pinned_) g(i) = 0.0;  // the solver never moves a pinned coordinate
    if (blend && std::isfinite(E)) keepWeightSum(*blend);
    return E;
  }

  // Gradient at X with the term weights `weights` (#terms, any sign) in place of the objective's,
  // pinned rows zero like evaluate()'s: with rates of the weights, the rate of the gradient.
  void gradient(const Points& X, const std::vector<double>& weights, Eigen::VectorXd& g) {
    assembler_.evaluate(X, &g, HessianKind::None, nullptr, nullptr, nullptr, &weights);
    for (int i : pinned_) g(i) = 0.0;
  }

  // Solutions D (3 #V by k) of Z^T H Z Y = Z^T R, D = Z Y, for the k columns of R (the
  // Newton step's right-hand side -(g + H dx)): zero on the fixed vertices and pinned
  // coordinates.
  bool direction(const Eigen::MatrixXd& rhs_full, Eigen::MatrixXd& d, bool definite_only) {
    Eigen::MatrixXd rhs = rhs_full, y;
    const SparseMatrix& A = reduce(rhs);
    if (rhs.rows() == 0) {  // the constraints pin every unknown: nothing left to solve
      d.setZero(rhs_full.rows(), rhs_full.cols());
      return true;
    }
    if (!linear_.solve(A, rhs, y, definite_only)) return false;
    d = expand(y);
    return true;
  }

  // The Newton step (d, dw) in positions and blend weights, in the same reduced unknowns:
  //   [Hxx Hxw] [d ]   [rx]
  //   [Hwx Hww] [dw] = [rw]
  // The whole matrix is definite when Hxx and its Schur complement are (definite_only).
  bool blendDirection(const Eigen::VectorXd& rx, const Eigen::VectorXd& rw,
                      const BlendDerivatives& b, Eigen::VectorXd& d, Eigen::VectorXd& dw,
                      bool definite_only) {
    const Eigen::Index n = rw.size();
    Eigen::MatrixXd R(rx.size(), n + 1);
    R.col(0) = rx;
    R.rightCols(n) = b.xw;
    const SparseMatrix& A = reduce(R);
    Eigen::VectorXd y;
    if (R.rows() == 0) {  // only the weights are free
      y.resize(0);
      Eigen::LLT<Eigen::MatrixXd> llt(b.ww);
      if (llt.info() != Eigen::Success) return false;
      dw = llt.solve(rw);
    } else if (!linear_.solveBordered(A, R.rightCols(n), b.ww, R.col(0), rw, y, dw,
                                      definite_only)) {
      return false;
    }
    d = expand(y);
    return d.allFinite() && dw.allFinite();
  }

  // Gradient as the solver sees it: only the unknowns it may move.
  double gradientNorm(const Eigen::VectorXd& g) const {
    if (!cs_.needsBasis()) return g.norm();
    return (cs_.basis().transpose() * g).norm();
  }

 private:
  // The system matrix in the unknowns the solver may move, with R (3 #V by k) taken there:
  // fixed vertices' rows zeroed and pinned coordinates given identity rows and columns (the
  // 3x3 blocks, and so the coarse grid, stay), or R -> Z^T R under linear rows.
  const SparseMatrix& reduce(Eigen::MatrixXd& R) {
    const SparseMatrix& H = assembler_.hessian();
    for (size_t i = 0; i < cs_.fixed().size(); ++i)
      if (cs_.fixed()[i]) R.middleRows<3>(3 * i).setZero();
    if (!cs_.needsBasis()) {
      if (pinned_.empty()) return H;
      masked_ = H;
      for (int k : pinned_offsets_) masked_.valuePtr()[k] = 0.0;
      for (int k : pinned_diagonal_) masked_.valuePtr()[k] = 1.0;
      for (int i : pinned_) R.row(i).setZero();
      return masked_;
    }
    const SparseMatrix& Z = cs_.basis();
    R = Eigen::MatrixXd(Z.transpose() * R);
    return Z.cols() == 0 ? H : reduced_.compute(H, Z, !linear_.needsFull());
  }
  // Displacements (3 #V by k) of solutions in reduce()'s unknowns.
  Eigen::MatrixXd expand(const Eigen::MatrixXd& y) const {
    if (cs_.needsBasis()) {
      if (y.rows() == 0) return Eigen::MatrixXd::Zero(cs_.basis().rows(), y.cols());
      return cs_.basis() * y;
    }
    Eigen::MatrixXd d = y;
    for (int i : pinned_) d.row(i).setZero();  // exactly, whatever the solver's tolerance
    return d;
  }

  const ConstraintSystem& cs_;
  LinearSolverBase& linear_;
  Assembler assembler_;
  std::vector<int> pinned_;  // pinned coordinates (3 v + axis) of free vertices, without Z
  std::vector<int> pinned_offsets_, pinned_diagonal_;  // their entries in the Hessian's values
  SparseMatrix masked_;
  ReducedProduct reduced_;
};

}  // namespace

// Everything a solve keeps from one iteration to the next, and across target changes.
struct Session::State {
  State(const Objective& objective, const Constraints& c, const Points& start,
        const SolverOptions& options);
  // Restarts the continuation at the current positions (after new targets, weights or
  // positions).
  void restart();
  // Energy, gradient g and Hessian of kind k at X, with hdx = H dx (NewtonSystem::evaluate):
  // those of the last call when it was at X with kind k (assembled) and dx is zero.
  double evaluate(HessianKind k, const Eigen::VectorXd& dx, Eigen::VectorXd& g,
                  Eigen::VectorXd& hdx);
  // Evaluates at X and solves for a step with solve(definite_only): on the exact Hessian first
  // when try_exact, on the solver's own kind when that one is indefinite. Returns whether a
  // solve succeeded (used_exact: on the exact Hessian); times and CG iterations go to res.
  template <class Solve>
  bool solveOnHessian(bool try_exact, const Eigen::VectorXd& dx, double& E, Eigen::VectorXd& g,
                      Eigen::VectorXd& hdx, SolveResult& res, bool& used_exact,
                      const Solve& solve);
  // Session::tangent.
  Points tangent(const std::vector<double>& weight_rate, const Points& target_rate);
  // Iterates from t0 until done, cancelled or the time limit (0: none); with at_least_one the
  // limit is a budget: the next iteration is predicted by the last one, and one is always run.
  SolveResult run(double limit, Clock::time_point t0, bool at_least_one);

  SolverOptions opt;
  Objective obj;  // a copy: a blend's weights change its terms as they move
  const TetMesh& mesh;
  std::unique_ptr<Constraints> constraints;  // what cs points into
  std::unique_ptr<ConstraintSystem> cs;
  std::unique_ptr<LinearSolverBase> linear;
  std::string linear_name;
  std::unique_ptr<NewtonSystem> system;
  BlendDerivatives blend;
  bool paper = false, barrier = false;
  HessianKind kind = HessianKind::Projected;
  int nw = 0;
  Eigen::VectorXd w, dw;
  Points X;
  // The continuation: targets(lambda) runs from the start (lambda = 0) to the goal (lambda = 1).
  double lambda = 0.0, max_dlambda = 1.0, dlambda = 1.0;
  bool reached = false;
  int stalled = 0;
  double g_ref = -1.0;
  bool exact_failed = false;  // the exact Hessian was indefinite at the last try
  bool rough_failed = false;  // a prediction was cut short: solve the next ones accurately
  int iterations = 0, reach_iterations = 0;  // since the targets were set
  bool finished = false;                     // nothing left to do at these targets
  Status status = Status::IterationLimit;
  std::string message;
  double last_iteration_seconds = 0.0;
  double diagonal = 0.0;  // of the rest positions' bounding box
  // The assembler holds the Hessian of assembled_kind at X, with energy_at and gradient_at.
  bool assembled = false;
  HessianKind assembled_kind = HessianKind::None;
  double energy_at = 0.0;
  Eigen::VectorXd gradient_at;
};

Session::State::State(const Objective& objective, const Constraints& c, const Points& start,
                      const SolverOptions& options)
    : opt(options),
      obj(objective),
      mesh(obj.mesh()),
      constraints(std::make_unique<Constraints>(c)),
      nw(objective.numWeights()),
      w(objective.weights()),
      dw(Eigen::VectorXd::Zero(objective.numWeights())),
      X(start) {
  if (std::string why = checkStart(obj, start); !why.empty()) throw std::invalid_argument(why);
  cs = std::make_unique<ConstraintSystem>(*constraints, mesh.rest(), start);
  std::vector<char> used(mesh.numVertices(), 0);
  for (const Term& t : obj.terms())
    for (int a = 0; a < 4; ++a) used[mesh.tets()(t.tet, a)] = 1;
  cs->fixUnused(used);

  paper = opt.mode == SolverMode::Paper;
  barrier = hasBarrier(obj.metric());
  int free_unknowns = 0;
  for (char f : cs->fixed()) free_unknowns += f ? 0 : 3;
  const bool use_cg = paper || opt.linear == LinearSolver::CG ||
                      (opt.linear == LinearSolver::Auto && free_unknowns >= opt.cg_threshold);
  linear = use_cg ? makeConjugateGradient(opt.cg_max_iterations) : makeCholesky();
  linear_name = linear->name();
  // A coarse grid makes CG's iterations independent of the mesh size far more than block Jacobi
  // alone; the paper's mode keeps the paper's block-Jacobi preconditioner.
  if (use_cg && !paper && opt.coarse_grid) {
    SparseMatrix P = gridCoarseSpace(start, cs->fixed());
    // In reduced unknowns the coarse space is Z^T P: Z's columns are unit ones off K and, on
    // K, null motions of the rows that are 1 at a vertex of their own, so these are near the
    // coarse motions taken to the unknowns the linear rows leave (Z leaves pinned coordinates
    // out). Without Z, pinned coordinates are fixed unknowns, like fixed vertices.
    if (cs->needsBasis())
      P = SparseMatrix(cs->basis().transpose() * P);
    else
      P.prune([&](int row, int, double) { return !cs->pinned()[row]; });
    linear->setCoarseSpace(std::move(P));
    linear_name += "+coarse";
  }
  system = std::make_unique<NewtonSystem>(obj, *cs, *linear);
  kind = paper ? HessianKind::Exact : HessianKind::Projected;
  diagonal = (mesh.rest().colwise().maxCoeff() - mesh.rest().colwise().minCoeff()).norm();
  restart();
}

void Session::State::restart() {
  // Transform paths are cut into pieces of at most 30 degrees, so that each straight sub-step
  // stays close to the rotation.
  lambda = 0.0;
  max_dlambda = std::min(1.0, (M_PI / 6.0) / std::max(cs->maxRotation(), 1e-12));
  dlambda = max_dlambda;
  // Targets met already (new weights at a converged state, a predictor that carried the handles
  // along, anchors or pins alone): no path to follow, and the first iteration is a converging
  // one (exact Hessian, Armijo) instead of a carrying one that takes any finite step.
  reached = cs->displacement(X, cs->targets(1.0)).lpNorm<Eigen::Infinity>() <= 1e-12 * diagonal;
  if (reached) lambda = 1.0;
  stalled = 0;
  g_ref = -1.0;
  exact_failed = rough_failed = false;
  iterations = 0;
  // Met at start counts as reached even when nothing is left to do (a line search finding no
  // decrease at the first iteration: a sample predicted onto its minimiser).
  reach_iterations = reached ? 1 : 0;
  finished = false;
  status = Status::IterationLimit;
  message.clear();
}

double Session::State::evaluate(HessianKind k, const Eigen::VectorXd& dx, Eigen::VectorXd& g,
                                Eigen::VectorXd& hdx) {
  if (assembled && assembled_kind == k && dx.isZero(0.0)) {
    g = gradient_at;
    hdx.setZero(dx.size());
    return energy_at;
  }
  energy_at = system->evaluate(X, k, dx, g, hdx, nw ? &blend : nullptr);
  gradient_at = g;
  assembled = true;
  assembled_kind = k;
  return energy_at;
}

template <class Solve>
bool Session::State::solveOnHessian(bool try_exact, const Eigen::VectorXd& dx, double& E,
                                    Eigen::VectorXd& g, Eigen::VectorXd& hdx, SolveResult& res,
                                    bool& used_exact, const Solve& solve) {
  bool ok = false;
  for (const HessianKind k : {try_exact ? HessianKind::Exact : kind, kind}) {
    auto te = Clock::now();
    E = evaluate(k, dx, g, hdx);
    res.element_seconds += since(te);
    auto ts = Clock::now();
    ok = solve(k == HessianKind::Exact && !paper);
    res.solve_seconds += since(ts);
    res.cg_iterations += linear->iterations;
    used_exact = ok && k == HessianKind::Exact && !paper;
    if (ok || k == kind) break;
    exact_failed = true;
  }
  return ok;
}

SolveResult Session::State::run(double limit, Clock::time_point t0, bool at_least_one) {
  SolveResult res;
  res.linear_solver = linear_name;
  double E = 0.0;  // energy at X, set by each evaluation
  Eigen::VectorXd g, hdx, d;
  if (!finished) status = Status::IterationLimit;

  for (int run_iterations = 0; !finished; ++run_iterations) {
    if (iterations >= opt.max_iterations) {
      status = Status::IterationLimit;
      finished = true;
      break;
    }
    if ((opt.cancel && opt.cancel->load())) {
      status = Status::Cancelled;
      break;
    }
    if (limit > 0 && !(at_least_one && run_iterations == 0) &&
        since(t0) + (at_least_one ? last_iteration_seconds : 0.0) > limit) {
      status = Status::TimeLimit;
      break;
    }
    const auto t_iteration = Clock::now();
    const double trial = reached ? 1.0 : std::min(1.0, lambda + dlambda);
    const Points T = cs->targets(trial);
    const Eigen::VectorXd dx =
        reached ? Eigen::VectorXd::Zero(3 * X.rows()) : cs->displacement(X, T);

    // Near the minimum the exact Hessian is usually definite and gives quadratic convergence;
    // it is tried first there (unless it just failed on a short step), the projection otherwise.
    const bool try_exact = reached && !paper && opt.exact_hessian_when_definite && !exact_failed;
    // While the handles are still moving the step is a prediction and may be rough; the
    // converging steps get the full CG accuracy, and so do the predictions once a rough one was
    // cut short: a rough solve leaves the interior behind the handles, the flip bound then cuts
    // the step to a few percent and the sub-steps collapse (a 256 x 128 UV sphere: 21 reaching
    // iterations with CG stopping after 2 to 11 iterations, against 3).
    linear->tolerance = reached || rough_failed
                            ? opt.cg_tolerance
                            : std::max(opt.cg_tolerance, opt.cg_reach_tolerance);
    bool used_exact = false;
    const bool ok =
        solveOnHessian(try_exact, dx, E, g, hdx, res, used_exact, [&](bool definite_only) {
          if (nw)
            return system->blendDirection(-(g + hdx),
                                          -(blend.gradient + blend.xw.transpose() * dx), blend,
                                          d, dw, definite_only);
          Eigen::MatrixXd D;
          if (!system->direction(-(g + hdx), D, definite_only)) return false;
          d = D.col(0);
          return true;
        });
    if (used_exact) ++res.exact_iterations;
    // stableNorm rather than std::hypot, which is the one symbol that would need glibc 2.35
    // (docs/addon.md, "glibc"); both scale against overflow.
    const double gnorm =
        nw ? Eigen::Vector2d(system->gradientNorm(g), blend.gradient.norm()).stableNorm()
           : system->gradientNorm(g);
    if (reached) {
      if (g_ref < 0) g_ref = std::max(gnorm, 1e-300);
      if (gnorm <= opt.gradient_tolerance * g_ref) {
        status = Status::Converged;
        finished = true;
        break;
      }
    }
    if (!ok) {
      status = Status::Unreachable;
      message = "the linear solve failed";
      finished = true;
      break;
    }
    d += dx;
    // The paper's safeguard: fall back to steepest descent when d is not a descent direction.
    const bool descent = !reached || g.dot(d) + (nw ? blend.gradient.dot(dw) : 0.0) <=
                                         -1e-12 * (d.squaredNorm() + dw.squaredNorm());
    if (!descent) {
      d = -g;
      if (nw) dw = -blend.gradient;
    }

    // Projected Newton keeps every metric flip-free: the step is cut at the flip bound, and a
    // trial with a flat or inverted tet is infeasible even where the metric is finite (ARAP,
    // stretch). The paper's mode relies on the barrier alone.
    double alpha = 1.0;
    if (!paper)
      alpha = std::min(
          1.0, opt.flip_safety * flipBound(X, asPoints(d), mesh.tets(), 1.0 / opt.flip_safety));
    // The blend must stay positive definite (a flip of M_k can leave det J > 0): its bound is
    // exact, like the flip bound, and taken in both modes.
    if (nw) alpha = std::min(alpha, opt.flip_safety * obj.blendBound(dw, 1.0 / opt.flip_safety));
    double E_new = std::numeric_limits<double>::infinity();
    const double slope = g.dot(d) + (nw ? blend.gradient.dot(dw) : 0.0);
    // The Newton decrement -slope on the exact, definite Hessian: below the tolerance, this
    // step is the last one (options.decrement_tolerance). The projected Hessian overstates the
    // curvature where the exact one is soft, so its decrement understates what is left (a
    // blend started far from its minimiser stopped 0.02 short that way); and a soft mode has a
    // small decrement for a long step, so the step must be short as well (1e-3 of the
    // diagonal: the next one, quadratically smaller, is below what a key can show).
    const bool last_step = reached && descent && used_exact && opt.decrement_tolerance > 0.0 &&
                           -slope <= opt.decrement_tolerance * std::max(std::abs(E), 1e-300) &&
                           d.lpNorm<Eigen::Infinity>() <= 1e-3 * diagonal;
    int backtracks = 0;
    for (; backtracks < 60; ++backtracks, alpha *= opt.backtrack) {
      const Points Y = step(X, d, alpha);
      if (nw) {
        try {  // the bound keeps the blends definite; rounding at it is a rejected trial
          obj.setWeights(w + alpha * dw);
        } catch (const std::invalid_argument&) {
          E_new = std::numeric_limits<double>::infinity();
          continue;
        }
      }
      E_new = obj.energy(Y);
      if (!paper && !barrier && std::isfinite(E_new) && flatTets(mesh, Y) > 0)
        E_new = std::numeric_limits<double>::infinity();
      // While reaching, the handles move and the energy may rise: only finiteness is asked.
      if (std::isfinite(E_new) && (!reached || E_new <= E + opt.armijo * alpha * slope)) break;
    }
    if (backtracks == 60) {
      if (reached) {  // no decrease left at machine precision
        if (nw) obj.setWeights(w);
        status = Status::Converged;
        finished = true;
        break;
      }
      alpha = 0.0;
    }
    const bool was_reached = reached;
    assembled = false;  // X or the blend weights moved, or the line search set and reset them
    if (alpha > 0.0) X = step(X, d, alpha);
    if (nw) {
      if (alpha > 0.0) w += alpha * dw;
      obj.setWeights(w);
    }
    if (alpha >= 1.0) exact_failed = false;  // a full step: close enough to try it again
    ++iterations;
    if (!reached) {
      // Part of the path gained: the whole sub-step, or the fraction alpha of it.
      const double gained = std::min(alpha, 1.0) * (trial - lambda);
      stalled = gained < 1e-6 ? stalled + 1 : 0;
      if (alpha >= 1.0) {
        lambda = trial;
        dlambda = std::min(max_dlambda, 2.0 * dlambda);
        if (lambda >= 1.0) {
          reached = true;
          reach_iterations = iterations;
        }
      } else {
        // The handles went the fraction alpha of the sub-step: the path goes on from there
        // (starting the next sub-step from lambda again would pull them back).
        lambda += alpha * (trial - lambda);
        rough_failed = true;
        dlambda = std::max(1e-12, dlambda * std::max(0.25, alpha));
      }
      if (alpha == 0.0) E_new = E;  // no step: X and its energy are unchanged
    }
    ++res.iterations;
    res.energy_history.push_back(E_new);
    res.targets_reached.push_back(was_reached);
    const double decrease = E - E_new;
    E = E_new;
    last_iteration_seconds = since(t_iteration);
    if (opt.progress && !opt.progress(res.iterations, E)) {
      status = Status::Cancelled;
      break;
    }
    if (stalled >= opt.max_stalled_steps) {
      status = Status::Unreachable;
      message = "the targets cannot be reached without inverting a tet";
      finished = true;
      break;
    }
    if (was_reached && ((decrease >= 0.0 && decrease <= opt.energy_tolerance * std::abs(E)) ||
                        (last_step && alpha >= 1.0))) {
      status = Status::Converged;
      finished = true;
      break;
    }
  }

  res.positions = X;
  res.weights = w;
  res.energy = obj.energy(X);
  res.handle_error = handleError(*constraints, X, mesh.rest());
  if (status == Status::Converged) {
    if (res.handle_error > 1e-6 * diagonal) {
      status = Status::Unreachable;
      message = "the targets contradict each other: least-squares handle error " +
                std::to_string(res.handle_error);
    }
  }
  if (status == Status::IterationLimit && !reached)
    message = "iteration limit reached before the handles reached their targets";
  res.status = status;
  res.message = message;
  res.reach_iterations = reach_iterations;
  res.total_seconds = since(t0);
  return res;
}

Session::Session(const Objective& objective, const Constraints& constraints, const Points& start,
                 const SolverOptions& options)
    : state_(std::make_unique<State>(objective, constraints, start, options)) {}

Session::~Session() = default;

void Session::setConstraints(const Constraints& constraints) {
  State& s = *state_;
  // Pins are bound with the session (identity rows, the coarse space, Z): other ones would be
  // ignored silently.
  const std::vector<CoordinatePin>& pins = s.constraints->pins;
  bool same_pins = constraints.pins.size() == pins.size();
  for (size_t i = 0; same_pins && i < pins.size(); ++i)
    same_pins = constraints.pins[i].vertex == pins[i].vertex &&
                constraints.pins[i].axis == pins[i].axis;
  if (!same_pins)
    throw std::invalid_argument("the new constraints pin other coordinates than the bound ones: "
                                "bind again");
  auto next = std::make_unique<Constraints>(constraints);
  // A transform group goes on from where it was heading; the offset of the current positions
  // from that transform (a goal not reached yet) fades out along the new path.
  for (size_t g = 0; g < next->groups.size() && g < s.constraints->groups.size(); ++g)
    next->groups[g].from = s.constraints->groups[g].to;
  s.cs->retarget(*next, s.X);
  s.constraints = std::move(next);
  s.restart();
}

void Session::setTermWeights(const std::vector<double>& weights) {
  State& s = *state_;
  s.obj.setTermWeights(weights);  // checks them first
  s.assembled = false;
  s.restart();
}

void Session::setPositions(const Points& X) {
  State& s = *state_;
  if (std::string why = checkStart(s.obj, X); !why.empty())
    throw std::invalid_argument("setPositions: " + why);
  s.X = X;
  s.assembled = false;
  setConstraints(*s.constraints);  // the paths start from X
}

void Session::setDecrementTolerance(double tolerance) {
  if (!(tolerance >= 0.0) || !std::isfinite(tolerance))
    throw std::invalid_argument("setDecrementTolerance: the tolerance must be finite and >= 0");
  state_->opt.decrement_tolerance = tolerance;
}

Points Session::State::tangent(const std::vector<double>& weight_rate, const Points& target_rate) {
  if (nw) throw std::invalid_argument("tangent: not for an objective with a blend (setBlend)");
  if (weight_rate.size() != obj.terms().size())
    throw std::invalid_argument("tangent: " + std::to_string(weight_rate.size()) +
                                " weight rates for " + std::to_string(obj.terms().size()) +
                                " terms");
  for (double r : weight_rate)
    if (!std::isfinite(r)) throw std::invalid_argument("tangent: weight rates must be finite");
  if (target_rate.rows() != constraints->numPoints() || !target_rate.allFinite())
    throw std::invalid_argument("tangent: need finite rates for the " +
                                std::to_string(constraints->numPoints()) +
                                " constrained points, got " +
                                std::to_string(target_rate.rows()));
  // The constrained unknowns' velocity: displacement() is affine in the targets and exact on
  // the points' own positions, so from those plus the rates it is the linearised motion.
  Points P(target_rate.rows(), 3);
  int i = 0;
  for (const PointGroup& group : constraints->groups)
    for (const MeshPoint& p : group.points) P.row(i++) = p.position(X).transpose();
  const Eigen::VectorXd vc = cs->displacement(X, P + target_rate);
  Eigen::VectorXd rate_gradient, g, hvc, v;
  system->gradient(X, weight_rate, rate_gradient);
  linear->tolerance = opt.cg_tolerance;
  double E = 0.0;
  bool used_exact = false;
  SolveResult timing;
  const bool ok = solveOnHessian(!paper && opt.exact_hessian_when_definite, vc, E, g, hvc, timing,
                                 used_exact, [&](bool definite_only) {
                                   Eigen::MatrixXd D;
                                   if (!system->direction(-(rate_gradient + hvc), D,
                                                          definite_only))
                                     return false;
                                   v = D.col(0);
                                   return v.allFinite();
                                 });
  if (!ok) throw std::runtime_error("tangent: the linear solve failed");
  return asPoints(v + vc);
}

Points Session::tangent(const std::vector<double>& weight_rate, const Points& target_rate) {
  return state_->tangent(weight_rate, target_rate);
}

SolveResult Session::run(double seconds) {
  return state_->run(seconds > 0 ? seconds : state_->opt.time_limit_seconds, Clock::now(), true);
}

const Points& Session::positions() const { return state_->X; }

bool Session::done() const { return state_->finished; }

SolveResult solve(const Objective& objective, const Constraints& constraints, const Points& start,
                  const SolverOptions& opt) {
  const auto t0 = Clock::now();
  std::unique_ptr<Session::State> state;
  try {
    state = std::make_unique<Session::State>(objective, constraints, start, opt);
  } catch (const std::invalid_argument& e) {
    SolveResult res;
    res.positions = start;
    res.weights = objective.weights();
    res.status = Status::InvalidInput;
    res.message = e.what();
    res.total_seconds = since(t0);
    return res;
  }
  return state->run(opt.time_limit_seconds, t0, false);
}

}  // namespace tetdeform
