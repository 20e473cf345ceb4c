#include "tetdeform/objective.h"

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include <Eigen/Cholesky>
#include <algorithm>

#include "parallel.h"
#include "tetdeform/flip_bound.h"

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

void Objective::setTermWeights(const std::vector<double>& weights) {
  if (weights.size() != terms_.size())
    throw std::invalid_argument("Objective::setTermWeights: " + std::to_string(weights.size()) +
                                " weights for " + std::to_string(terms_.size()) + " terms");
  for (size_t k = 0; k < weights.size(); ++k)
    if (!std::isfinite(weights[k]) || weights[k] < 0.0)
      throw std::invalid_argument("Objective::setTermWeights: weight " + std::to_string(k) +
                                  " is negative or not finite");
  for (size_t k = 0; k < weights.size(); ++k) terms_[k].weight = weights[k];
}

void Objective::setBlend(std::vector<Mat3> S, const Eigen::VectorXd& weights) {
  const size_t n = weights.size();
  if (n == 0 || S.size() != terms_.size() * n)
    throw std::invalid_argument("Objective::setBlend: need #terms * #weights = " +
                                std::to_string(terms_.size() * n) + " matrices, got " +
                                std::to_string(S.size()));
  for (size_t k = 0; k < S.size(); ++k)
    if (!S[k].allFinite() || !S[k].isApprox(S[k].transpose(), 1e-9))
      throw std::invalid_argument("Objective::setBlend: matrix " + std::to_string(k) +
                                  " is not finite and symmetric");
  if (base_.empty()) {
    base_.resize(terms_.size());
    for (size_t k = 0; k < terms_.size(); ++k) base_[k] = terms_[k].B;
  }
  S_ = std::move(S);
  weights_ = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(n));
  setWeights(weights);
}

Mat3 Objective::blend(int k, const Eigen::VectorXd& w) const {
  Mat3 M = Mat3::Zero();
  for (int i = 0; i < numWeights(); ++i) M += w(i) * blendMatrix(k, i);
  return M;
}

double Objective::blendBound(const Eigen::VectorXd& dw, double cap) const {
  // A symmetric M + s dM that starts definite stays so until its determinant first vanishes
  // (its eigenvalues move continuously): the flip bound of the 3x3 pair.
  double bound = cap;
  const int n = static_cast<int>(terms_.size());
#pragma omp parallel for reduction(min : bound) schedule(static) if (n >= kParallelMinimum)
  for (int k = 0; k < n; ++k) bound = std::min(bound, flipBound(blend(k, weights_), blend(k, dw), cap));
  return bound;
}

void Objective::setWeights(const Eigen::VectorXd& w) {
  if (w.size() != weights_.size())
    throw std::invalid_argument("Objective::setWeights: " + std::to_string(w.size()) +
                                " weights for a blend of " + std::to_string(weights_.size()));
  const int n = static_cast<int>(terms_.size());
  int indefinite = -1;
#pragma omp parallel for schedule(static) if (n >= kParallelMinimum)
  for (int k = 0; k < n; ++k) {
    const Mat3 M = blend(k, w);
    if (Eigen::LLT<Mat3>(M).info() != Eigen::Success) {
#pragma omp critical
      indefinite = k;
    }
    terms_[k].B = base_[k] * M;
  }
  if (indefinite >= 0) {
    for (int k = 0; k < n; ++k) terms_[k].B = base_[k] * blend(k, weights_);
    throw std::invalid_argument("Objective::setWeights: the blend of term " +
                                std::to_string(indefinite) + " is not positive definite");
  }
  weights_ = w;
}

}  // namespace tetdeform
