// Flip-free minimisation of an Objective under Constraints.
//
// Projected Newton (analytic PSD Hessians, sparse Cholesky or preconditioned CG), or the paper's
// own inexact Newton ("paper" mode, Sec. 4.3). Handles are reached by a flip-free continuation:
// each Newton step also carries the constrained points the rest of the way to their targets, and
// the step is cut at the exact flip bound, so a handle moves only as far as the mesh can follow.
#pragma once
#include <atomic>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "tetdeform/constraints.h"
#include "tetdeform/objective.h"

namespace tetdeform {

enum class SolverMode { ProjectedNewton, Paper };
enum class LinearSolver { Auto, Cholesky, CG };
enum class Status { Converged, IterationLimit, TimeLimit, Unreachable, Cancelled, InvalidInput };

const char* statusName(Status s);
SolverMode solverModeFromName(const std::string& name);  // "newton" | "paper"

struct SolverOptions {
  SolverMode mode = SolverMode::ProjectedNewton;
  LinearSolver linear = LinearSolver::Auto;
  // Auto picks CG at or above this many free unknowns. On the bar benchmark CG (two-level) beat
  // CHOLMOD at every size from 8k tets (README); below ~1000 vertices a factorization costs
  // milliseconds and is immune to bad conditioning, so small meshes keep Cholesky.
  int cg_threshold = 3000;
  int max_iterations = 200;
  // Stop when ||g|| <= gradient_tolerance * ||g_0|| after the targets are reached ...
  double gradient_tolerance = 1e-6;
  // ... or when an iteration lowers the energy by less than energy_tolerance * |E| ...
  double energy_tolerance = 1e-10;
  // ... or, once the targets are reached, when the Newton decrement -g.d of the step d just
  // solved on the exact Hessian, definite, is <= decrement_tolerance * |E| and the step no
  // longer than 1e-3 of the rest diagonal: the step
  // is taken (with the line search; a full one is required) and ends the solve, without the
  // confirming iteration the energy test needs. The decrement is twice the decrease the
  // quadratic model predicts (Boyd & Vandenberghe, "Convex Optimization", Sec. 9.5.1), and what
  // is left after a full step is far smaller, so this tolerance may be much looser than the
  // energy one: 1e-7 with a tangent predictor gives the energy test's minimisers to 6e-7 of the
  // diagonal in half the iterations (tests/native/test_continuation.cpp). 0: off (projected
  // Newton only; the paper's mode ignores it).
  double decrement_tolerance = 0.0;
  double cg_tolerance = 1e-4;        // relative residual of the inner CG solves
  double cg_reach_tolerance = 1e-2;  // the same while the handles are being carried
  int cg_max_iterations = 1000;
  // Projected Newton's CG adds a coarse-grid correction to block Jacobi (two-level).
  bool coarse_grid = true;
  double armijo = 1e-4;      // mu of the Armijo condition
  double backtrack = 0.5;    // beta of the backtracking
  double flip_safety = 0.9;  // fraction of the exact flip bound a step may take
  // Once the targets are reached, try Newton on the exact Hessian and fall back to the projected
  // one only when it is indefinite: projection alone converges linearly near the minimum.
  bool exact_hessian_when_definite = true;
  // Give up on reaching the targets when this many successive steps move them < 1e-9 of the way.
  int max_stalled_steps = 20;
  double time_limit_seconds = 0.0;  // 0: none
  // Called after each iteration with (iteration, energy); return false to cancel.
  std::function<bool(int, double)> progress;
  // Checked every iteration; set from another thread to cancel.
  const std::atomic<bool>* cancel = nullptr;
};

struct SolveResult {
  Points positions;  // #V by 3: the last iterate (flip-free for every metric in projected
                     // Newton, for barrier metrics in paper mode); the start for InvalidInput
  Status status = Status::InvalidInput;
  std::string message;
  int iterations = 0;
  int cg_iterations = 0;
  int reach_iterations = 0;  // iterations until the targets were reached (1 when met at start)
  int exact_iterations = 0;  // iterations that used the exact (definite) Hessian
  double energy = 0.0;
  double handle_error = 0.0;
  std::vector<double> energy_history;  // energy after each iteration
  std::vector<bool> targets_reached;   // per iteration: were the targets reached before it
  double element_seconds = 0.0;        // energy, gradient and Hessian evaluation
  double solve_seconds = 0.0;          // linear solves
  double total_seconds = 0.0;
  std::string linear_solver;  // "cholmod", "ldlt", "cg"
  Eigen::VectorXd weights;    // the blend weights at positions (Objective::setBlend), else empty
};

// A solve kept alive across changes of the targets, for live editing: the constraint system,
// the Hessian's pattern and assembly, the symbolic factorization or CG preconditioner, the
// coarse grid, the positions and blend weights persist, and run() works within a time budget.
class Session {
 public:
  // Binds objective (copied) and constraints from start (#V by 3, flip-free). Throws
  // std::invalid_argument on input solve() reports as InvalidInput.
  Session(const Objective& objective, const Constraints& constraints, const Points& start,
          const SolverOptions& options = {});
  ~Session();
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

  // New targets for the same groups and points: the continuation restarts from the current
  // positions, transform groups going on from the transforms they were heading for (their
  // `from` is ignored). Throws std::invalid_argument on other groups, other pins or bad
  // targets.
  void setConstraints(const Constraints& constraints);
  // New weights (#terms, finite, >= 0) for the objective's terms, the same tets and matrices:
  // the next sample of a morph, E(x, t) = sum_k w_k(t) Psi(A(x_e) B_k). The pattern, colouring,
  // constraint system and symbolic factorization or coarse space are kept; the convergence
  // tests and the continuation restart from the current positions. Throws
  // std::invalid_argument on another size or a bad value.
  void setTermWeights(const std::vector<double>& weights);
  // Moves the current iterate to X (#V by 3, flip-free, finite energy), e.g. a predictor
  // x + dt tangent(...) cut at the flip bound. X is a new start, as if the session were bound
  // from it: constrained points are carried from their positions in X to their targets (a
  // predictor that moved them with their targets leaves nothing to carry), and pinned
  // coordinates are held at their values in X (tangent() leaves them still). Restarts the
  // continuation. Throws std::invalid_argument on bad X, leaving the session as it was.
  void setPositions(const Points& X);
  // options.decrement_tolerance from the next run() on: a start predicted close to the minimiser
  // may stop on the decrement, one from farther should not (see SolverOptions).
  void setDecrementTolerance(double tolerance);
  // Tangent v = dx/dt (#V by 3) of the path of minimisers x(t) through the current positions,
  // for term weights moving at weight_rate (#terms, any sign) and the constrained points at
  // target_rate (#points by 3, the constraints' point order: groups, then points; zero rows
  // for static ones). Differentiating grad E(x(t), t) = 0 gives H v = -d(grad E)/dt, the
  // Davidenko equation, whose Euler step x + dt v is the predictor of numerical continuation
  // (Allgower & Georg, "Numerical Continuation Methods", Sec. 2.2). d(grad E)/dt is the gradient
  // with the weights weight_rate (it is linear in them), and H the exact Hessian at the current
  // positions when definite (the projected one otherwise), in the unknowns a Newton step
  // moves, solved by the same linear solver. Pinned coordinates and fixed vertices not in a
  // point have zero velocity. Reuses the Hessian last assembled when it is at the current
  // positions and weights (a run that stopped on the gradient test), else assembles it once.
  // Throws std::invalid_argument on bad sizes or an objective with a blend
  // (Objective::setBlend), std::runtime_error when the linear solve fails.
  Points tangent(const std::vector<double>& weight_rate, const Points& target_rate);
  // Iterates until converged, unreachable, cancelled, options.max_iterations since the last
  // setConstraints, setTermWeights or setPositions, or `seconds` (0: options.time_limit_seconds per run): an iteration is not
  // started when the last one says it would end past the budget, but each run takes at least
  // one. Returns this run's figures (iterations, cg_iterations, seconds) with the current,
  // flip-free positions; reach_iterations counts since setConstraints, setTermWeights or
  // setPositions (0: not reached yet).
  SolveResult run(double seconds = 0.0);
  // The current iterate (#V by 3).
  const Points& positions() const;
  // True when run() has nothing left to do at the current targets (converged, or stopped for
  // good: unreachable, invalid).
  bool done() const;

 private:
  struct State;
  std::unique_ptr<State> state_;
  friend SolveResult solve(const Objective&, const Constraints&, const Points&,
                           const SolverOptions&);
};

// Minimises objective from start (#V by 3, must be flip-free) subject to constraints; with a
// blend (Objective::setBlend), jointly in the positions and the blend weights, from its weights.
SolveResult solve(const Objective& objective, const Constraints& constraints, const Points& start,
                  const SolverOptions& options = {});

}  // namespace tetdeform
