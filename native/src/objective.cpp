#include "tetdeform/objective.h"

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "parallel.h"

namespace tetdeform {

std::vector<Term> deformationTerms(const TetMesh& mesh) {
  std::vector<Term> terms(mesh.numTets());
  const double total = mesh.totalRestVolume();
  for (int t = 0; t < mesh.numTets(); ++t)
    terms[t] = Term{t, mesh.restInverse(t), mesh.restVolume(t) / total};
  return terms;
}

std::vector<Term> scaledDeformationTerms(const TetMesh& mesh, const std::vector<Mat3>& U) {
  if (static_cast<int>(U.size()) != mesh.numTets())
    throw std::invalid_argument("scaledDeformationTerms: need one U per tet");
  std::vector<Term> terms = deformationTerms(mesh);
  for (int t = 0; t < mesh.numTets(); ++t) {
    if (!(U[t].determinant() > 0.0))
      throw std::invalid_argument("scaledDeformationTerms: U of tet " + std::to_string(t) +
                                  " is not orientation preserving");
    terms[t].B = terms[t].B * U[t].inverse();
  }
  return terms;
}

Objective::Objective(const TetMesh& mesh, Metric m, double volume_stiffness)
    : Objective(mesh, deformationTerms(mesh), m, volume_stiffness) {}

Objective::Objective(const TetMesh& mesh, std::vector<Term> terms, Metric m,
                     double volume_stiffness)
    : mesh_(std::make_shared<const TetMesh>(mesh)),
      terms_(std::move(terms)),
      metric_(m),
      kappa_(volume_stiffness) {
  if (!(std::isfinite(kappa_) && kappa_ >= 0.0))
    throw std::invalid_argument("Objective: the volume stiffness must be finite and >= 0, got " +
                                std::to_string(kappa_));
  if (kappa_ > 0.0 && !hasBarrier(m))
    throw std::invalid_argument(std::string("Objective: a volume stiffness needs a barrier metric "
                                            "(lsd or imr), not ") +
                                metricName(m));
  for (size_t k = 0; k < terms_.size(); ++k) {
    const Term& t = terms_[k];
    if (t.tet < 0 || t.tet >= mesh.numTets())
      throw std::invalid_argument("Objective: term " + std::to_string(k) + " names tet " +
                                  std::to_string(t.tet) + " out of range");
    if (!t.B.allFinite() || !std::isfinite(t.weight) || t.weight < 0.0)
      throw std::invalid_argument("Objective: term " + std::to_string(k) +
                                  " has a non-finite matrix or a negative weight");
  }
  if (terms_.empty()) throw std::invalid_argument("Objective: no terms");
}

Mat3 Objective::deformationGradient(const Points& X, int k) const {
  return edgeMatrix(X, mesh_->tets(), terms_[k].tet) * terms_[k].B;
}

double Objective::energy(const Points& X) const {
  double E = 0.0;
  const int n = static_cast<int>(terms_.size());
#pragma omp parallel for reduction(+ : E) schedule(static) if (n >= kParallelMinimum)
  for (int k = 0; k < n; ++k)
    E += terms_[k].weight * energyValue(metric_, deformationGradient(X, k), kappa_);
  return E;
}

std::vector<double> Objective::termEnergies(const Points& X) const {
  std::vector<double> e(terms_.size());
  const int n = static_cast<int>(terms_.size());
#pragma omp parallel for schedule(static) if (n >= kParallelMinimum)
  for (int k = 0; k < n; ++k) e[k] = energyValue(metric_, deformationGradient(X, k), kappa_);
  return e;
}

}  // namespace tetdeform
