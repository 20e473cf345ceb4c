// Deformation transfer (Song & Liu, Sec. 5.3, Eq. 7): a source's deformation, tet by tet, given
// to a target with its own rest shape.
//
// The source's rest and deformed states give per tet G = A(x') A(x)^-1; each target tet is given
// the G of its source tet (the same tet for compatible meshes, the source tet holding its
// centroid for any two overlapping meshes) and the deformed target minimises
// sum_e |y_e| L(H_e G_e^-1) = sum_e |y_e| L(A(y'_e) A(y_e)^-1 G_e^-1): the objective's terms
// with B = A(y)^-1 G^-1, the form of a per-tet scale target (scaledDeformationTerms with U = G).
#pragma once
#include <vector>

#include "tetdeform/objective.h"
#include "tetdeform/solver.h"

namespace tetdeform {

// The #T deformation gradients G_e = A(deformed_e) A(rest_e)^-1 of mesh (deformed #V by 3).
std::vector<Mat3> deformationGradients(const TetMesh& mesh, const Points& deformed);

// The path from I (t = 0) to G (t = 1, det G > 0): the polar rotation of G = R S turned by the
// fraction t of its angle, its stretch S blended linearly; det stays > 0 on the way.
Mat3 partialGradient(const Mat3& G, double t);

struct TransferOptions {
  Metric metric = Metric::LSD;
  SolverOptions solver;
  // The gradients are followed from I to G in steps turning no tet by more than this. Each
  // step costs about a plain edit's iterations: 90 degrees reached every transfer measured
  // (a 180 degree twist in two steps) at a third of the cost of 30.
  double max_step_degrees = 90.0;
};

// The deformed target (#V by 3) from its rest, with target tet e given the gradient G[e] (#T of
// them). Anchors stay at rest. Without anchors the gradients fix the result up to a rigid
// motion: each solve pins one (rigidPins), and the result is then moved by the rigid motion
// that best fits it onto `reference` (#V by 3: where the source's deformation carries the
// target's rest vertices), each vertex's misfit weighted by its volume and taken relative to how
// far the source carries it, so that where the source does not move, the target does not.
SolveResult transfer(const TetMesh& target, const std::vector<Mat3>& G,
                     const std::vector<int>& anchors, const Points& reference,
                     const TransferOptions& options = {});

}  // namespace tetdeform
