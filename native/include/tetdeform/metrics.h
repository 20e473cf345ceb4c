// Quality figures of a deformation result (the paper's Table 2 and the flip check).
#pragma once
#include <vector>

#include "tetdeform/constraints.h"
#include "tetdeform/energy.h"
#include "tetdeform/tet_mesh.h"

namespace tetdeform {

struct ResultMetrics {
  double volume_ratio = 1.0;  // deformed total volume / rest total volume
  double stretch = 1.0;       // sum L2(J) det(J) |e| / sum det(J) |e|  (Table 2; 1 = rigid)
  double min_det = 1.0;       // min over tets of det J
  double max_det = 1.0;
  int inverted = 0;                // tets with det J <= 0
  double energy = 0.0;             // sum |e| Psi(J) / sum |e|
  double max_energy = 0.0;         // max over tets of Psi(J)
  std::vector<double> tet_energy;  // #T values of Psi(J); +inf on inverted tets for barriers
};

// Metrics of positions X (#V by 3) of mesh under metric m. The energies are those the solver
// minimises for the same problem: with the volume stiffness kappa (energy.h) and, when scale
// holds #T matrices, of J U_t^-1 (the targets of scaledDeformationTerms); volume, stretch and det
// are always of J itself.
ResultMetrics computeMetrics(const TetMesh& mesh, const Points& X, Metric m, double kappa = 0.0,
                             const std::vector<Mat3>& scale = {});

// Largest distance of a constrained point from its final target.
double handleError(const Constraints& c, const Points& X, const Points& rest);

}  // namespace tetdeform
