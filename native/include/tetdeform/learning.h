// Deformation learning (Song & Liu, Sec. 5.4, Eqs. 8-9): an edit that follows the style of
// example poses.
//
// Examples X_1..X_n are poses of a source X with the tets of the target Y (the paper's X = Y
// case is the target itself). Per tet e and example i, G_ie = A(x_ie) A(x_e)^-1 and its polar
// factors G_ie^-1 = S_ie R_ie (Eq. 8). The edit minimises, jointly in the positions Y' and the
// weights w, sum_e |e| L(H_e sum_i w_i S_ie) with H_e = A(y'_e) A(y_e)^-1 (Eq. 9): the
// rotations drop out (L is rotation invariant), and the bending of an example is carried by the
// pattern of stretch and compression in its S. With H = G_i the blend with w = e_i gives
// H S_i = R_i^T, a rotation: every example is a minimiser of its own weights. The weights may
// extrapolate past an example but keep their sum 1 (an affine blend: along w itself the blend
// would scale every tet's target, and LSD and the volume term would follow with the body's
// volume); the solver keeps every sum w_i S_ie positive definite with an exact step bound, as it
// keeps tets from flipping (Objective::blendBound).
#pragma once
#include <vector>

#include "tetdeform/objective.h"

namespace tetdeform {

// The blend matrices S (#T * n, tet-major) of the examples (each #V by 3, flip-free, the tets
// of source): the stretch of G^-1 per tet and example, with S = I (the rest pose) first when
// include_rest. Throws std::invalid_argument on a state of the wrong size or an inverted tet.
std::vector<Mat3> learningStretches(const TetMesh& source, const std::vector<Points>& examples,
                                    bool include_rest);

// The weights a learning solve starts from, summing to 1 as they then stay: the rest pose alone
// (1, 0, ..., 0) when it is an example, where the objective is plain deformation; else the
// examples' mean.
Eigen::VectorXd learningStartWeights(int num_examples, bool include_rest);

// The deformation objective of target (Eq. 2, metric m, volume term kappa) with the blend of
// Eq. 9 set from the examples of source (same tets; source may be target itself).
Objective learningObjective(const TetMesh& target, const TetMesh& source,
                            const std::vector<Points>& examples, bool include_rest, Metric m,
                            double volume_stiffness = 0.0);

}  // namespace tetdeform
