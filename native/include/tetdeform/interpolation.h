// Interpolation of compatible tet meshes (Song & Liu, Sec. 5.2, Eq. 6), generalised to K states.
//
// States M_0..M_{K-1} (#V by 3 each) share the tets of one TetMesh and are each flip-free. The
// blend with weights w_k minimises sum_k w_k E_k(M), E_k the deformation energy of M_k -> M: two
// (or K) terms per tet, B = A(M_k)^-1 with weight w_k |e_k| / sum |e_k|. A sequence of samples is
// solved by continuation, each from the one before (predicted by linear extrapolation, cut at
// the flip bound), so every sample stays flip-free and many turns come out right.
//
// Rigid motions: without anchors the energy is invariant to them. Each solve then pins a 3-2-1
// set of coordinates of its start (an exact elimination, not a regularised solve) and the
// result is moved rigidly onto the weighted blend sum_k w_k M_k (volume-weighted centroid and
// best-fit rotation), so a sequence neither drifts nor pops. With anchors, the anchored
// vertices go to the blend of their positions in the states and must hold the rigid motion
// (at least three non-collinear vertices).
#pragma once
#include <functional>
#include <string>
#include <vector>

#include "tetdeform/objective.h"
#include "tetdeform/solver.h"

namespace tetdeform {

// Terms of the K-way blend: per state k with weights[k] > 0 and per tet, B = A(states[k])^-1
// and weight (weights[k] / sum weights) |e_k| / sum_e |e_k|. Throws std::invalid_argument on
// a state of the wrong size, an inverted or flat tet in a state, or weights < 0 / summing to 0.
std::vector<Term> interpolationTerms(const TetMesh& mesh, const std::vector<Points>& states,
                                     const std::vector<double>& weights);

// sum_k w_k states[k] / sum_k w_k (#V by 3): where anchors go and what an unanchored blend is
// aligned to.
Points blendPositions(const std::vector<Points>& states, const std::vector<double>& weights);

// A 3-2-1 set of six coordinates of X (#V by 3) that removes its rigid motions: the vertex
// nearest the centroid (3), the one farthest from it (2), the one farthest from their line (1),
// axes chosen for the best-conditioned elimination of the three rotations.
std::vector<CoordinatePin> rigidPins(const Points& X);

// The rigid motion (4x4) that best fits X (#V by 3) onto reference (#V by 3), weighting vertex
// v by vertex_weights[v] (Kabsch).
Mat4 rigidFit(const Points& X, const Points& reference, const std::vector<double>& vertex_weights);

// Moves X by rigidFit(X, reference, vertex_weights).
void alignRigidly(Points& X, const Points& reference, const std::vector<double>& vertex_weights);

// Each vertex's share of the rest volume (a quarter of each of its tets), #V values.
std::vector<double> vertexVolumes(const TetMesh& mesh);

struct InterpolationOptions {
  Metric metric = Metric::LSD;
  SolverOptions solver;
  // Start each sample from a linear extrapolation of the two before it, cut at the flip bound.
  bool predictor = true;
};

// One K-way blend from start (#V by 3, flip-free), anchors held at the blend of their state
// positions. Throws std::invalid_argument on bad input (see interpolationTerms, anchors).
SolveResult interpolate(const TetMesh& mesh, const std::vector<Points>& states,
                        const std::vector<double>& weights, const Points& start,
                        const std::vector<int>& anchors, const InterpolationOptions& options = {});

struct MorphResult {
  std::vector<Points> positions;     // one #V by 3 array per sample reached
  std::vector<SolveResult> samples;  // per sample reached (integer samples: no solve, 0 its)
  Status status = Status::Converged;  // Converged when every sample was reached
  std::string message;                // which sample failed and why
  double total_seconds = 0.0;
};

// The chain morph M_0 -> M_1 -> ... -> M_{K-1}: samples sorted in [0, K-1]; sample s in segment
// i = floor(s) blends states i and i+1 with t = s - i (Eq. 6); integer samples return the states
// exactly. Continuation runs across segments. progress(i, n) after each sample may return false
// to cancel; a sample that cannot be reached flip-free ends the sequence (the samples before it
// are kept). Throws std::invalid_argument on bad input.
MorphResult morphSequence(const TetMesh& mesh, const std::vector<Points>& states,
                          const std::vector<double>& samples, const std::vector<int>& anchors,
                          const InterpolationOptions& options = {},
                          const std::function<bool(int, int)>& progress = {});

}  // namespace tetdeform
