// Internal: constraints turned into what Newton's method needs — vertices fixed outright,
// linear rows C x_K = t on the remaining vertices K (eliminated through a null-space basis N),
// and the targets of every point along the continuation path lambda in [0, 1].
#pragma once
#include <Eigen/Dense>
#include <string>
#include <vector>

#include "assembly.h"
#include "tetdeform/constraints.h"

namespace tetdeform {

class ConstraintSystem {
 public:
  // Throws std::invalid_argument on out-of-range vertices or conflicting constraints.
  ConstraintSystem(const Constraints& c, const Points& rest, const Points& start);

  // The same groups and points with new targets (or transforms), the path now starting from
  // start: what fixed(), the linear rows and basis() depend on is kept. Throws
  // std::invalid_argument when c has other groups or point counts.
  void retarget(const Constraints& c, const Points& start);

  // #V flags: vertex fixed outright (a single-vertex point, or in no term).
  const std::vector<char>& fixed() const { return fixed_; }
  // Fixes vertices that no term touches (their Hessian rows would be empty).
  void fixUnused(const std::vector<char>& used);
  bool hasLinearRows() const { return !k_vertices_.empty(); }
  // True when the linear rows leave some of their vertices free to move (the Newton system is
  // then solved in the reduced unknowns of basis()); rows that determine their vertices make
  // them fixed() instead.
  bool needsBasis() const { return needs_basis_; }
  // 3 #V flags: coordinates pinned at their start values (CoordinatePin).
  const std::vector<char>& pinned() const { return pinned_; }
  // Largest rotation angle of the transform groups (radians), to bound continuation steps.
  double maxRotation() const { return max_rotation_; }

  // Target of every point at lambda (#points by 3).
  Points targets(double lambda) const;
  // Displacement (3 #V) that moves the constrained unknowns of X onto the targets T; the K
  // part is the least-squares (minimum-norm) correction.
  Eigen::VectorXd displacement(const Points& X, const Points& T) const;
  // Z (3 #V by n) mapping reduced unknowns to displacements: identity on the unpinned
  // coordinates of non-K (and fixed) vertices, the null space of C (per coordinate) on K. Only
  // when needsBasis().
  const SparseMatrix& basis() const { return Z_; }

 private:
  // Per group: the targets' source, the points' start positions, the transform pivots.
  void setPath(const Constraints& c, const Points& start);

  struct Point {
    MeshPoint p;
    int group;
    Vec3 start, rest;
  };
  std::vector<Point> points_;
  std::vector<const PointGroup*> groups_;
  std::vector<Vec3> pivot_;  // per group, centre of its transform path
  std::vector<char> fixed_;
  std::vector<int> fixed_point_;  // per vertex, the point that fixes it, or -1
  std::vector<int> rows_;         // points that are linear rows
  std::vector<int> k_vertices_, k_index_;
  struct KGroup {
    std::vector<int> vertices;  // indices into k_vertices_ coupled by rows
    Eigen::MatrixXd pinv;       // (C^T C)^+ on them: least-squares correction from C^T r
  };
  SparseMatrix C_;  // #rows by |K|
  std::vector<KGroup> groups_k_;
  bool needs_basis_ = false;
  SparseMatrix Z_;
  double max_rotation_ = 0.0;
  std::vector<char> pinned_;
};

}  // namespace tetdeform
