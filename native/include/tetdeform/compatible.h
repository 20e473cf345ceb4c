// A compatible tet state M_1 from a target shape (Sec. 5.2 needs M_0 and M_1 over the same tets).
//
// Mesh bind: the given vertices (the surface) go to their targets, the others are untangled
// from wherever the rest positions put them (untangle.h), then the metric is minimised with the
// surface held: no straight-line path, so parts turned by more than 180 degrees work.
// Cage bind: the cage is fitted flip-free to targets of embedded points by the untangler with a
// least-squares data term (a soft fit; the residual is reported for the caller to blend in).
#pragma once
#include <string>
#include <vector>

#include "tetdeform/solver.h"
#include "tetdeform/untangle.h"

namespace tetdeform {

struct CompatibleOptions {
  Metric metric = Metric::LSD;
  UntangleOptions untangle;
  SolverOptions solver;     // the final minimisation of a mesh bind
  double data_weight = 1e4;  // the cage fit's data term (see UntangleProblem)
};

// What the target surface of a mesh bind shows when no flip-free state is found for it (checked
// when the given vertices include the whole boundary, so that they make the target surface).
enum class TargetProblem {
  None,              // nothing found (or the boundary not all given)
  InsideOut,         // a piece encloses no positive volume (mirrored): refused before untangling
  SelfIntersecting,  // faces of the target surface intersect (SurfaceReport's test)
};

// "none", "inside out", "self-intersecting".
const char* targetProblemName(TargetProblem problem);

struct CompatibleResult {
  Points positions;  // #V by 3 (flip-free when ok)
  bool ok = false;
  std::string message;  // why not ok: which tets and vertices stay inverted, or the solver
  Status status = Status::InvalidInput;  // of the final solve (mesh bind)
  int iterations = 0;                    // untangler L-BFGS plus final Newton iterations
  double seconds = 0.0;
  double min_det = 0.0;
  std::vector<int> inverted;  // tets with det J <= 0 (the untangler's min_det) at the end
  UntangleStop untangle_stop = UntangleStop::Positive;  // why the untangler stopped, if it ran
  TargetProblem target_problem = TargetProblem::None;   // mesh bind: named in the message
  // Mesh bind: tets with all four vertices given (the surface) and inverted or flat at the
  // targets; when any, nothing is tried (only more interior vertices can help).
  std::vector<int> held_inverted;
  Points residual;            // cage bind: #P by 3 targets minus fitted points
  double max_residual = 0.0;  // cage bind: the largest residual distance
};

// Mesh bind: vertices (#n) at targets (#n by 3), the rest flip-free. When the vertices include
// the whole boundary, a target surface that is inside out is refused at once, and when no state
// is found the message says where the target surface intersects itself, if it does.
CompatibleResult compatibleState(const TetMesh& mesh, const std::vector<int>& vertices,
                                 const Points& targets, const CompatibleOptions& options = {});

// Cage bind: cage positions with points (#P, weighted cage vertices) near targets (#P by 3).
CompatibleResult fitCage(const TetMesh& cage, const std::vector<MeshPoint>& points,
                         const Points& targets, const CompatibleOptions& options = {});

}  // namespace tetdeform
