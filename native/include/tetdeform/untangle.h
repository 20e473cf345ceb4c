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

struct UntangleOptions {
  int max_outer = 60;        // eps updates
  int max_inner = 400;       // L-BFGS iterations per eps
  int history = 10;          // L-BFGS memory
  bool stop_when_positive = true;  // stop as soon as every tet is positive (else converge)
  double min_det = 1e-8;     // "positive": det J above this
};

struct UntangleResult {
  Points positions;  // #V by 3
  bool ok = false;   // every tet has det J > min_det
  int iterations = 0;  // L-BFGS iterations in all
  int outer = 0;       // eps values tried
  double min_det = 0.0;
  double eps = 0.0;
  std::vector<int> inverted;  // tets with det J <= min_det at the end
  double seconds = 0.0;
};

// Minimises problem from start (#V by 3) with decreasing eps until every tet is positive.
UntangleResult untangle(const UntangleProblem& problem, const Points& start,
                        const UntangleOptions& options = {});

}  // namespace tetdeform
