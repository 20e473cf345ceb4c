#include "tetdeform/objective.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>
#include <stdexcept>
#include <string>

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

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr int kMinPartTerms = 64;  // smaller parts keep the per-tet volume term

}  // namespace

void Objective::averageVolume() {
  if (kappa_ == 0.0 || numWeights() > 0) return;
  const TetMesh& mesh = *mesh_;
  const int n = static_cast<int>(terms_.size());
  // Connected pieces: union-find over the terms' vertices.
  std::vector<int> root(mesh.numVertices());
  std::iota(root.begin(), root.end(), 0);
  auto find = [&root](int v) {
    while (root[v] != v) v = root[v] = root[root[v]];
    return v;
  };
  for (const Term& t : terms_)
    for (int a = 1; a < 4; ++a) root[find(mesh.tets()(t.tet, a))] = find(mesh.tets()(t.tet, 0));
  // A part: one piece and one target volume change det U = 1 / (det B det A) (to a relative
  // 1e-9), so that a region grown by a scale target (Fig. 5) keeps its own volume. The terms of
  // a part of fewer than kMinPartTerms (tets of a painted gradient of targets) keep the per-tet
  // term: alone it is the same energy, and a few together would lock much as they did, each
  // part costing a dense column.
  std::map<std::pair<int, long long>, int> part;
  std::vector<int> key_of(n), size;
  for (int k = 0; k < n; ++k) {
    const Term& t = terms_[k];
    const double target = -std::log(t.B.determinant() * 6.0 * mesh.restVolume(t.tet));
    const std::pair<int, long long> key{find(mesh.tets()(t.tet, 0)), std::llround(target * 1e9)};
    key_of[k] = part.emplace(key, static_cast<int>(part.size())).first->second;
    size.resize(part.size(), 0);
    ++size[key_of[k]];
  }
  std::vector<int> group_of(part.size(), -1);
  int ng = 0;
  for (size_t p = 0; p < part.size(); ++p)
    if (size[p] >= kMinPartTerms) group_of[p] = ng++;
  term_group_.resize(n);
  group_start_.assign(ng + 1, 0);
  for (int k = 0; k < n; ++k) {
    term_group_[k] = group_of[key_of[k]];
    if (term_group_[k] >= 0) ++group_start_[term_group_[k] + 1];
  }
  for (int g = 0; g < ng; ++g) group_start_[g + 1] += group_start_[g];
  group_terms_.resize(group_start_[ng]);
  std::vector<int> fill(group_start_.begin(), group_start_.end() - 1);
  for (int k = 0; k < n; ++k)
    if (term_group_[k] >= 0) group_terms_[fill[term_group_[k]]++] = k;
}

bool Objective::volumeState(const Points& X, VolumeState& s) const {
  const int n = static_cast<int>(terms_.size()), ng = numVolumeGroups();
  s.det.resize(n);
  s.pressure.resize(n);
  s.ratio.resize(ng);
  s.curvature.resize(ng);
  int flat = 0;
#pragma omp parallel for reduction(+ : flat) schedule(static) if (n >= kParallelMinimum)
  for (int k = 0; k < n; ++k) {
    s.det[k] = deformationGradient(X, k).determinant();
    if (!(s.det[k] > kDetEpsilon)) ++flat;
  }
  if (flat) return false;
  std::vector<double> slope(ng);
  s.energy = 0.0;
  for (int g = 0; g < ng; ++g) {
    double w = 0.0, v = 0.0;
    for (int i = group_start_[g]; i < group_start_[g + 1]; ++i) {
      w += terms_[group_terms_[i]].weight;
      v += terms_[group_terms_[i]].weight * s.det[group_terms_[i]];
    }
    const double r = w > 0.0 ? v / w : 1.0, l = std::log(r);
    s.ratio[g] = r;
    // phi = (log r)^2: phi' = 2 log r / r, phi'' = 2 (1 - log r) / r^2; dr/d(det J_k) = w_k / W_g
    // turns W_g kappa phi' into kappa phi' per unit of the term's weight.
    slope[g] = 2.0 * kappa_ * l / r;
    s.curvature[g] = w > 0.0 ? 2.0 * kappa_ * (1.0 - l) / (r * r * w) : 0.0;
    s.energy += w * kappa_ * l * l;
  }
  for (int k = 0; k < n; ++k) s.pressure[k] = term_group_[k] >= 0 ? slope[term_group_[k]] : 0.0;
  return true;
}

double Objective::energy(const Points& X) const {
  double E = 0.0;
  const int n = static_cast<int>(terms_.size());
#pragma omp parallel for reduction(+ : E) schedule(static) if (n >= kParallelMinimum)
  for (int k = 0; k < n; ++k)
    E += terms_[k].weight * energyValue(metric_, deformationGradient(X, k), termStiffness(k));
  if (!averagesVolume() || !std::isfinite(E)) return E;
  VolumeState s;
  return volumeState(X, s) ? E + s.energy : kInf;
}

std::vector<double> Objective::termEnergies(const Points& X) const {
  std::vector<double> e(terms_.size());
  const int n = static_cast<int>(terms_.size());
#pragma omp parallel for schedule(static) if (n >= kParallelMinimum)
  for (int k = 0; k < n; ++k)
    e[k] = energyValue(metric_, deformationGradient(X, k), termStiffness(k));
  VolumeState s;
  if (!averagesVolume() || !volumeState(X, s)) return e;
  for (int k = 0; k < n; ++k) {
    if (term_group_[k] < 0) continue;
    const double l = std::log(s.ratio[term_group_[k]]);
    e[k] += kappa_ * l * l;
  }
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
  group_start_.clear();  // the per-part volume term is not for blends (averageVolume)
  group_terms_.clear();
  term_group_.clear();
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
