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
  // New weights (#terms, finite, >= 0) for the same terms (tets and matrices): the next blend of
  // a morph (Eq. 6 at another t) keeps everything built on the terms, such as a solver's
  // Hessian pattern. Throws std::invalid_argument on another size or a bad value.
  void setTermWeights(const std::vector<double>& weights);

  // Deformation learning (Song & Liu, Sec. 5.4, Eq. 9): term k's matrix becomes
  // B_k * M_k(w), M_k(w) = sum_i w_i S[k * n + i] (n = weights.size() examples, #terms * n
  // symmetric matrices S), and the weights w join the positions as unknowns of solve(), which
  // keeps their sum (an affine blend when it is 1, as learningStartWeights' is).
  // Throws std::invalid_argument on sizes that do not match or an M_k(weights) that is not
  // positive definite.
  void setBlend(std::vector<Mat3> S, const Eigen::VectorXd& weights);
  // Number of blend weights (0: a plain objective).
  int numWeights() const { return static_cast<int>(weights_.size()); }
  // The current blend weights; setWeights changes them and every term's matrix with them.
  const Eigen::VectorXd& weights() const { return weights_; }
  void setWeights(const Eigen::VectorXd& weights);
  // S_ki: example i's blend matrix of term k.
  const Mat3& blendMatrix(int k, int i) const { return S_[k * numWeights() + i]; }
  // B_k before the blend: M_k(w) multiplies it on the right.
  const Mat3& baseMatrix(int k) const { return base_[k]; }
  // M_k(w) at the given weights.
  Mat3 blend(int k, const Eigen::VectorXd& weights) const;
  // The largest t <= cap for which every M_k(weights() + s dw), 0 <= s < t, is positive
  // definite: the blend's counterpart of the flip bound.
  double blendBound(const Eigen::VectorXd& dw, double cap) const;

 private:
  std::shared_ptr<const TetMesh> mesh_;
  std::vector<Term> terms_;
  Metric metric_;
  double kappa_ = 0.0;
  std::vector<Mat3> base_, S_;  // with a blend: the terms' own B, and S (#terms * n)
  Eigen::VectorXd weights_;
};

}  // namespace tetdeform
