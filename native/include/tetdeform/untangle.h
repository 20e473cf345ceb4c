// Foldover-free placement of free vertices from any start, tangled or not, after Garanzha,
// Kaporin, Kudryavtseva, Protais, Ray, Sokolov 2021, "Foldover-free maps in 50 lines of code":
// the barrier metric with chi(D, eps) = (D + sqrt(eps^2 + D^2)) / 2 in place of D = det J is
// finite for every J, and minimising it while eps decreases (their schedule) drives every tet
// positive when a positive placement exists. Minimised by L-BFGS.
//
// An optional data term sum_p ||x_p - y_p||^2 on points x_p of the mesh (weighted sums of
// vertices) fits the mesh to targets y_p softly (a cage to an embedded shape).
#pragma once
#include <string>
#include <vector>

#include "tetdeform/constraints.h"
#include "tetdeform/energy.h"
#include "tetdeform/tet_mesh.h"

namespace tetdeform {

// chi(D, eps) = (D + sqrt(eps^2 + D^2)) / 2, evaluated without cancellation for D < 0.
double regularizedDeterminant(double D, double eps);

// The metric m (LSD or IMR) of J with chi(det J, eps) in place of det J; with P, its gradient
// dPsi/dJ. Throws std::invalid_argument for a metric without a barrier.
double regularizedEnergy(Metric m, const Mat3& J, double eps, Mat3* P = nullptr);

// What untangle() minimises, with its data: a problem over the vertices not fixed.
struct UntangleProblem {
  const TetMesh* mesh = nullptr;
  Metric metric = Metric::LSD;
  std::vector<char> fixed;        // #V flags: vertices held where the start has them
  std::vector<MeshPoint> points;  // data points (may be empty)
  Points targets;                 // #points by 3 targets of the data points
  // Weight of the data term, relative to the mean squared distance over the bounding-box
  // diagonal: data = weight * mean_p ||x_p - y_p||^2 / diag^2.
  double data_weight = 1e4;

  // sum_e |e|/|M| Psi_eps(J_e) + data at X (#V by 3); with G, the gradient (#V by 3, zero rows
  // on fixed vertices).
  double energy(const Points& X, double eps, Points* G = nullptr) const;
};

// The outer loop runs while it makes progress (fewer inverted tets or a larger min det J within
// `patience` eps updates) and stops on stagnation; the counts and the time are safety caps only.
struct UntangleOptions {
  int max_outer = 10000;     // cap on eps updates
  int max_inner = 1000;      // cap on L-BFGS iterations per eps (each stops when it converges)
  double max_seconds = 60.0;  // cap on the whole run
  int patience = 40;         // eps updates in a row without progress before giving up
  int history = 10;          // L-BFGS memory
  bool stop_when_positive = true;  // stop as soon as every tet is positive (else converge)
  double min_det = 1e-8;     // "positive": det J above this
};

// Why untangle() stopped.
enum class UntangleStop {
  Positive,      // every tet positive (stop_when_positive)
  Converged,     // every tet positive and the energy no longer decreases
  Stagnated,     // `patience` eps updates without fewer inverted tets or a larger min det J
  HeldInverted,  // tets whose four vertices are all fixed are inverted or flat: not tried
  OuterLimit,    // max_outer reached while still making progress
  TimeLimit,     // max_seconds reached while still making progress
};

// "positive", "converged", "stagnated", "held tets inverted", "eps update limit", "time limit".
const char* untangleStopName(UntangleStop stop);

struct UntangleResult {
  Points positions;  // #V by 3
  bool ok = false;   // every tet has det J > min_det
  UntangleStop stop = UntangleStop::Positive;
  int iterations = 0;  // L-BFGS iterations in all
  int outer = 0;       // eps values tried
  double min_det = 0.0;
  double eps = 0.0;
  std::vector<int> inverted;  // tets with det J <= min_det at the end
  // Tets whose four vertices are all fixed and which are inverted or flat at the start: no
  // placement of the free vertices changes them (stop HeldInverted).
  std::vector<int> held_inverted;
  double seconds = 0.0;
};

// Minimises problem from start (#V by 3) with decreasing eps until every tet is positive, the
// run stagnates or a cap is reached; refuses up front (stop HeldInverted, start returned) when
// tets with only fixed vertices are inverted or flat.
UntangleResult untangle(const UntangleProblem& problem, const Points& start,
                        const UntangleOptions& options = {});

}  // namespace tetdeform
