// Interpolation of compatible tet meshes (Song & Liu, Sec. 5.2, Eq. 6), generalised to K states.
//
// States M_0..M_{K-1} (#V by 3 each) share the tets of one TetMesh and are each flip-free. The
// blend with weights w_k minimises sum_k w_k E_k(M), E_k the deformation energy of M_k -> M: two
// (or K) terms per tet, B = A(M_k)^-1 with weight w_k |e_k| / sum |e_k|. A sequence of samples is
// solved by continuation, each from the one before (predicted by linear extrapolation, cut at
// the flip bound), so every sample stays flip-free and many turns come out right.
//
// Rigid motions: without anchors the energy is invariant to them. Each solve then pins a 3-2-1
// set of coordinates of its start (an exact elimination, not a regularised solve). One blend
// (interpolate) is then moved rigidly onto the states (see alignRigidly). A sequence places each
// sample by its best rigid fit onto the sample before (the least rigid motion between
// neighbours, whatever the pins did), solves the segment's end the same way, and moves every
// sample by its share t of the rigid motion from that end onto the end state: no drift, no pops
// (a best fit against the states is ill posed once they differ by a full turn, and the pins'
// gauge turns with the vertices they hold), and the states exactly at integer samples. With
// anchors, the anchored vertices go to the blend of their positions in the states and must hold
// the rigid motion (at least three non-collinear vertices).
//
// Shape keys play a morph as the linear crossfade of neighbouring samples, which shrinks what
// turns between them (a chord is shorter than its arc). With a crossfade tolerance the sequence
// checks every gap at its middle against the blend solved there and inserts that blend as a
// sample where the crossfade misses.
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

// sum_k w_k states[k] / sum_k w_k (#V by 3): where anchors go.
Points blendPositions(const std::vector<Points>& states, const std::vector<double>& weights);

// A 3-2-1 set of six coordinates of X (#V by 3) that removes its rigid motions: the vertex
// nearest the centroid (3), the one farthest from it (2), the one farthest from their line (1),
// axes chosen for the best-conditioned elimination of the three rotations.
std::vector<CoordinatePin> rigidPins(const Points& X);

// How well pins (rigidPins' layout) still hold the rotations at X (#V by 3): the
// conditioning of their elimination against that of rigidPins(X), in [0, 1] up to rounding.
double pinConditioning(const Points& X, const std::vector<CoordinatePin>& pins);

// Moves X (#V by 3) rigidly onto the blend of states (each #V by 3) with weights: the centroid
// to the blend of the states' centroids, the rotation to the weighted quaternion mean of the
// best-fit rotations onto each state (Kabsch, vertex v weighted by vertex_weights[v]). Each
// best fit is well posed where the linear blend of the states is not (it collapses between
// states turned far apart), and with one weight 1 it is the plain best fit onto that state.
void alignRigidly(Points& X, const std::vector<Points>& states, const std::vector<double>& weights,
                  const std::vector<double>& vertex_weights);

// The rigid motion (4x4) that best fits X (#V by 3) onto reference (#V by 3), weighting vertex
// v by vertex_weights[v] (Kabsch).
Mat4 rigidFit(const Points& X, const Points& reference, const std::vector<double>& vertex_weights);

// Each vertex's share of the rest volume (a quarter of each of its tets), #V values.
std::vector<double> vertexVolumes(const TetMesh& mesh);

struct InterpolationOptions {
  Metric metric = Metric::LSD;
  double volume_stiffness = 0.0;  // kappa of every term (Objective): kappa (log det J)^2
  SolverOptions solver;
  // morphSequence: start each sample of the continuation from the quadratic through the two
  // before it with the tangent of the path of minimisers (Session::tangent), cut at the flip
  // bound; such a sample then stops on the Newton decrement at predicted_decrement (positions
  // within about 2e-5 of the diagonal of a 1e-13 solve on the twisted bars of the tests, in
  // about two Newton iterations). The decrement is no test for a start far from the minimiser
  // (a slender bar's blend from rest stopped 0.02 short at 1e-7): the other solves keep
  // solver.decrement_tolerance.
  bool predictor = true;
  double predicted_decrement = 1e-7;
  // morphSequence: > 0 checks the crossfade of every gap between neighbouring samples at its
  // middle (CrossfadeError) and inserts the blend solved there as a sample where any figure
  // exceeds this relative tolerance, worst gap first, up to max_samples samples in all.
  double crossfade_tolerance = 0.0;
  int max_samples = 1025;
};

// The linear crossfade C = (X_a + X_b) / 2 of a gap's two samples against the blend X solved at
// the gap's middle.
struct CrossfadeError {
  double tet = 0.0;     // max over tets of |vol(C_e) - vol(X_e)| / vol(X_e)
  double volume = 0.0;  // |vol(C) - vol(X)| / vol(X), the whole mesh
  int inverted = 0;     // tets C inverts or flattens
  // True when C has no inverted tet and both volume figures are <= tolerance.
  bool within(double tolerance) const;
};

// The figures of C (#V by 3) against X (#V by 3) over the tets of mesh.
CrossfadeError crossfadeError(const TetMesh& mesh, const Points& C, const Points& X);

// One K-way blend from start (#V by 3, flip-free), anchors held at the blend of their state
// positions (none: aligned rigidly onto the states). Throws std::invalid_argument on bad input (see interpolationTerms, anchors).
SolveResult interpolate(const TetMesh& mesh, const std::vector<Points>& states,
                        const std::vector<double>& weights, const Points& start,
                        const std::vector<int>& anchors, const InterpolationOptions& options = {});

struct MorphResult {
  std::vector<double> values;        // the sample value of each position, ascending
  std::vector<Points> positions;     // one #V by 3 array per sample reached
  // Per sample reached, its solve's figures (integer samples: no solve, 0 iterations); their
  // positions are empty (positions holds the placed samples).
  std::vector<SolveResult> samples;
  Status status = Status::Converged;  // Converged when every sample was reached
  std::string message;                // which sample failed and why
  // With a crossfade tolerance: the worst figures over the final gaps (each figure its own
  // maximum), how many gap middles were solved to measure them, and whether every gap is
  // within the tolerance (false when max_samples stopped the refinement).
  CrossfadeError crossfade;
  int checks = 0;
  bool crossfade_met = true;
  double total_seconds = 0.0;
};

// The chain morph M_0 -> M_1 -> ... -> M_{K-1}: samples sorted in [0, K-1]; sample s in segment
// i = floor(s) blends states i and i+1 with t = s - i (Eq. 6); integer samples return the states
// exactly. Continuation runs across segments. With options.crossfade_tolerance the states
// between the first and last sample join the samples and gaps are refined (values: the samples
// solved). progress(i, n) after each solve (n: an estimate while refining) may return false to
// cancel; a sample that cannot be reached flip-free ends the sequence (the samples before it
// are kept). Throws std::invalid_argument on bad input.
MorphResult morphSequence(const TetMesh& mesh, const std::vector<Points>& states,
                          const std::vector<double>& samples, const std::vector<int>& anchors,
                          const InterpolationOptions& options = {},
                          const std::function<bool(int, int)>& progress = {});

}  // namespace tetdeform
