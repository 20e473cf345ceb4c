// The objective every application minimises: sum over terms of w * Psi(A(x_e) * B).
//
// A term is (tet, B, w). Plain deformation uses B = A(e)^-1 and w = |e| / sum |e| (Eq. 2 of the
// paper); scale and shear targets B = A^-1 U^-1; interpolation two terms per tet (Eq. 6);
// deformation transfer B = A(y)^-1 G^-1 (Eq. 7). One code path serves them all.
#pragma once
#include <memory>
#include <vector>

#include "tetdeform/energy.h"
#include "tetdeform/tet_mesh.h"
#include "tetdeform/types.h"

namespace tetdeform {

// One energy term: tet index, the 3x3 matrix in place of A(e)^-1, and a weight.
struct Term {
  int tet = 0;
  Mat3 B = Mat3::Identity();
  double weight = 1.0;
};

// Terms of plain deformation of mesh: B = A(e)^-1, w = |e| / total volume.
std::vector<Term> deformationTerms(const TetMesh& mesh);

// Terms with per-tet scale/shear targets: B = A(e)^-1 U_t^-1, #T matrices U_t (Fig. 5).
std::vector<Term> scaledDeformationTerms(const TetMesh& mesh, const std::vector<Mat3>& U);

// Sum of weighted per-term energies over a fixed tet connectivity.
//
// volume_stiffness kappa >= 0 adds kappa * (log det J)^2 to every term's Psi (energy.h); 0 is the
// plain metric. It is accepted with the barrier metrics (LSD, IMR) only: the term makes ARAP and
// STRETCH barriers too, but the solver takes the flip bound only for hasBarrier(metric()).
class Objective {
 public:
  // Plain deformation of mesh under metric m.
  Objective(const TetMesh& mesh, Metric m, double volume_stiffness = 0.0);
  // General form: terms over the tets of mesh (term.tet indexes mesh.tets()).
  Objective(const TetMesh& mesh, std::vector<Term> terms, Metric m, double volume_stiffness = 0.0);

  const TetMesh& mesh() const { return *mesh_; }
  const std::vector<Term>& terms() const { return terms_; }
  Metric metric() const { return metric_; }
  double volumeStiffness() const { return kappa_; }

  // J of term k at positions X.
  Mat3 deformationGradient(const Points& X, int k) const;
  // Total energy at X (#V by 3); +inf when a barrier term is infinite.
  double energy(const Points& X) const;
  // Per-term energies (#terms), +inf where infinite.
  std::vector<double> termEnergies(const Points& X) const;

 private:
  std::shared_ptr<const TetMesh> mesh_;
  std::vector<Term> terms_;
  Metric metric_;
  double kappa_ = 0.0;
};

}  // namespace tetdeform
