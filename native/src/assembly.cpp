#include "assembly.h"

#include <algorithm>
#include <array>
#include <cstdint>
#include <limits>
#include <stdexcept>

#include "parallel.h"
#include "spectral.h"

namespace tetdeform {

Eigen::Matrix<double, 4, 3> vertexMap(const Mat3& B) {
  Eigen::Matrix<double, 4, 3> W;
  W.row(0) = -B.colwise().sum();
  W.bottomRows<3>() = B;
  return W;
}

void elementDerivatives(const Mat3& B, double w, const Mat3& P, const Mat9* HJ,
                        Eigen::Matrix<double, 3, 4>& g, Mat12* He) {
  const Eigen::Matrix<double, 4, 3> W = vertexMap(B);
  g.noalias() = w * P * W.transpose();
  if (!He) return;
  // He = K^T HJ K with K = W^T (x) I3: exploit the Kronecker structure instead of dense 9x12.
  Eigen::Matrix<double, 9, 12> T;
  for (int b = 0; b < 4; ++b)
    for (int k = 0; k < 3; ++k)
      T.col(3 * b + k) = W(b, 0) * HJ->col(k) + W(b, 1) * HJ->col(3 + k) + W(b, 2) * HJ->col(6 + k);
  for (int a = 0; a < 4; ++a)
    for (int i = 0; i < 3; ++i)
      He->row(3 * a + i) =
          w * (W(a, 0) * T.row(i) + W(a, 1) * T.row(3 + i) + W(a, 2) * T.row(6 + i));
}

namespace {

// Spreads the bits of a 10-bit integer three apart (Morton code helper).
uint32_t spread(uint32_t x) {
  x = (x | (x << 16)) & 0x030000FF;
  x = (x | (x << 8)) & 0x0300F00F;
  x = (x | (x << 4)) & 0x030C30C3;
  return (x | (x << 2)) & 0x09249249;
}

// Terms sorted along a Morton curve of their tet centroids, so that a run of terms touches a
// compact set of vertices and matrix entries.
std::vector<int> spatialOrder(const Objective& obj) {
  const TetMesh& mesh = obj.mesh();
  const Vec3 lo = mesh.rest().colwise().minCoeff(), hi = mesh.rest().colwise().maxCoeff();
  const Vec3 scale = 1023.0 * (hi - lo).cwiseMax(1e-300).cwiseInverse();
  const auto& terms = obj.terms();
  std::vector<std::pair<uint32_t, int>> code(terms.size());
  for (size_t k = 0; k < terms.size(); ++k) {
    Vec3 c = Vec3::Zero();
    for (int a = 0; a < 4; ++a) c += mesh.rest().row(mesh.tets()(terms[k].tet, a)).transpose();
    const Vec3 q = ((0.25 * c - lo).cwiseProduct(scale)).cwiseMax(0.0).cwiseMin(1023.0);
    code[k] = {
        spread(uint32_t(q.x())) | spread(uint32_t(q.y())) << 1 | spread(uint32_t(q.z())) << 2,
        static_cast<int>(k)};
  }
  std::sort(code.begin(), code.end());
  std::vector<int> order(terms.size());
  for (size_t k = 0; k < terms.size(); ++k) order[k] = code[k].second;
  return order;
}

// Greedy colouring of chunks of consecutive terms so that no two chunks of one colour share a
// vertex: a colour's chunks are then scattered in parallel without atomics, each chunk
// serially and cache-friendly. Chunks that would need a colour past 63 go to one last colour,
// scattered serially.
constexpr int kSerialColor = 64;

void colourChunks(const Objective& obj, const std::vector<int>& order, int chunk_size,
                  std::vector<int>& chunk_start, std::vector<int>& chunk_order,
                  std::vector<int>& color_start) {
  const auto& tets = obj.mesh().tets();
  const auto& terms = obj.terms();
  const int n = static_cast<int>(order.size());
  chunk_start.clear();
  for (int b = 0; b < n; b += chunk_size) chunk_start.push_back(b);
  chunk_start.push_back(n);
  const int nchunks = static_cast<int>(chunk_start.size()) - 1;
  std::vector<uint64_t> used(obj.mesh().numVertices(), 0);
  std::vector<int> color(nchunks);
  int ncolors = 0;
  for (int k = 0; k < nchunks; ++k) {
    uint64_t mask = 0;
    for (int i = chunk_start[k]; i < chunk_start[k + 1]; ++i)
      for (int a = 0; a < 4; ++a) mask |= used[tets(terms[order[i]].tet, a)];
    const int c = ~mask ? __builtin_ctzll(~mask) : kSerialColor;
    if (c < kSerialColor)
      for (int i = chunk_start[k]; i < chunk_start[k + 1]; ++i)
        for (int a = 0; a < 4; ++a) used[tets(terms[order[i]].tet, a)] |= uint64_t(1) << c;
    color[k] = c;
    ncolors = std::max(ncolors, c + 1);
  }
  color_start.assign(ncolors + 1, 0);
  for (int c : color) ++color_start[c + 1];
  for (int c = 0; c < ncolors; ++c) color_start[c + 1] += color_start[c];
  chunk_order.resize(nchunks);
  std::vector<int> fill(color_start.begin(), color_start.end() - 1);
  for (int k = 0; k < nchunks; ++k) chunk_order[fill[color[k]]++] = k;
}

}  // namespace

Assembler::Assembler(const Objective& objective, std::vector<char> constrained, bool full)
    : objective_(objective), constrained_(std::move(constrained)), full_(full) {
  const TetMesh& mesh = objective.mesh();
  const int nv = mesh.numVertices();
  const auto& tets = mesh.tets();
  if (static_cast<int>(constrained_.size()) != nv)
    throw std::logic_error("Assembler: constrained flags must have one entry per vertex");

  std::vector<char> used_tet(mesh.numTets(), 0);
  for (const Term& t : objective.terms()) used_tet[t.tet] = 1;

  // Vertex pairs (row, col) of stored 3x3 blocks, sorted by column then row: the CSC order.
  std::vector<int64_t> pairs;
  pairs.reserve(static_cast<size_t>(mesh.numTets()) * (full ? 16 : 10) + nv);
  auto key = [nv](int64_t row, int64_t col) { return col * nv + row; };
  for (int v = 0; v < nv; ++v) pairs.push_back(key(v, v));
  for (int t = 0; t < mesh.numTets(); ++t) {
    if (!used_tet[t]) continue;
    for (int a = 0; a < 4; ++a)
      for (int b = 0; b < 4; ++b) {
        const int r = tets(t, a), c = tets(t, b);
        if (r != c && (full || r > c) && !constrained_[r] && !constrained_[c])
          pairs.push_back(key(r, c));
      }
  }
  std::sort(pairs.begin(), pairs.end());
  pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());

  std::vector<int> first(nv + 1, 0);  // pairs of column vertex j: [first[j], first[j+1])
  for (int64_t p : pairs) ++first[p / nv + 1];
  for (int j = 0; j < nv; ++j) first[j + 1] += first[j];
  if (static_cast<int64_t>(pairs.size()) * 9 > std::numeric_limits<int>::max())
    throw std::length_error("Assembler: Hessian too large for 32-bit indices");

  column_nnz_.resize(nv);
  H_.resize(3 * nv, 3 * nv);
  H_.resizeNonZeros(static_cast<Eigen::Index>(pairs.size()) * 9);
  int* outer = H_.outerIndexPtr();
  int* inner = H_.innerIndexPtr();
  outer[0] = 0;
  for (int j = 0; j < nv; ++j) {
    const int nb = first[j + 1] - first[j];
    column_nnz_[j] = 3 * nb;
    for (int c = 0; c < 3; ++c) {
      int* rows = inner + outer[3 * j + c];
      for (int p = 0; p < nb; ++p)
        for (int r = 0; r < 3; ++r)
          rows[3 * p + r] = 3 * static_cast<int>(pairs[first[j] + p] % nv) + r;
      outer[3 * j + c + 1] = outer[3 * j + c] + 3 * nb;
    }
  }
  auto offset = [&](int r, int c) {  // start of block (r, c) in the values, column 3c
    auto begin = pairs.begin() + first[c], end = pairs.begin() + first[c + 1];
    return outer[3 * c] + 3 * static_cast<int>(std::lower_bound(begin, end, key(r, c)) - begin);
  };

  block_.assign(static_cast<size_t>(mesh.numTets()) * 16, -1);
  for (int t = 0; t < mesh.numTets(); ++t) {
    if (!used_tet[t]) continue;
    for (int a = 0; a < 4; ++a)
      for (int b = 0; b < 4; ++b) {
        const int r = tets(t, a), c = tets(t, b);
        const bool stored =
            r == c ? !constrained_[r] : (full || r > c) && !constrained_[r] && !constrained_[c];
        if (stored) block_[16 * t + 4 * a + b] = offset(r, c);
      }
  }
  for (int v = 0; v < nv; ++v)
    if (constrained_[v]) identity_.push_back(offset(v, v));

  term_order_ = spatialOrder(objective);
  // Enough chunks per colour for two threads, few enough to keep chunks cache-sized.
  const int chunk = std::clamp(static_cast<int>(term_order_.size()) / 64, 16, 512);
  colourChunks(objective, term_order_, chunk, chunk_start_, chunk_order_, color_start_);
}

double Assembler::evaluate(const Points& X, Eigen::VectorXd* gradient, HessianKind kind,
                           const Eigen::VectorXd* dx, Eigen::VectorXd* hdx,
                           BlendDerivatives* blend, const std::vector<double>* term_weights) {
  if (!gradient) return objective_.energy(X);
  const TetMesh& mesh = objective_.mesh();
  const auto& tets = mesh.tets();
  const auto& terms = objective_.terms();
  const Metric metric = objective_.metric();
  const double kappa = objective_.volumeStiffness();
  const int nv = mesh.numVertices();
  gradient->setZero(3 * nv);
  if (hdx) hdx->setZero(3 * nv);
  double* values = H_.valuePtr();
  const bool hessian = kind != HessianKind::None;
  if (hessian) std::fill(values, values + H_.nonZeros(), 0.0);
  const bool need_he = hessian || hdx;
  const int nw = blend ? objective_.numWeights() : 0;
  // Per chunk: dE/dw and the lower triangle of d2E/dw2, summed once the loop is done (chunks of
  // one colour run in parallel; their vertices, and so their rows of xw, are disjoint).
  std::vector<Eigen::VectorXd> weight_sums(nw ? chunk_start_.size() - 1 : 0,
                                           Eigen::VectorXd::Zero(nw + nw * nw));
  if (blend) {
    blend->xw.setZero(hessian ? 3 * nv : 0, nw);
  }

  double energy = 0.0;
  int infinite = 0;
  for (int c = 0; c + 1 < static_cast<int>(color_start_.size()); ++c) {
    const bool parallel =
        c < kSerialColor && static_cast<int>(term_order_.size()) >= kParallelMinimum;
#pragma omp parallel for reduction(+ : energy, infinite) schedule(dynamic) if (parallel)
    for (int ci = color_start_[c]; ci < color_start_[c + 1]; ++ci) {
      const int chunk = chunk_order_[ci];
      std::vector<Mat3> D(nw), Q(nw);
      for (int idx = chunk_start_[chunk]; idx < chunk_start_[chunk + 1]; ++idx) {
        const Term& term = terms[term_order_[idx]];
        const double weight = term_weights ? (*term_weights)[term_order_[idx]] : term.weight;
        const Mat3 J = edgeMatrix(X, tets, term.tet) * term.B;
        double psi;
        Mat3 P;
        Eigen::Matrix<double, 3, 4> g;
        Mat12 He;
        bool finite;
        Mat9 HJ;
        SpectralHessian S;
        if (kind == HessianKind::Exact) {
          finite = energyGradient(metric, J, psi, P, kappa) && energyHessian(metric, J, HJ, kappa);
          if (finite) elementDerivatives(term.B, weight, P, &HJ, g, &He);
        } else if (need_he) {
          // The projected Hessian goes from the SVD frame straight to the vertices.
          finite = projectedSpectral(metric, J, psi, P, S, kappa);
          if (finite) {
            const Eigen::Matrix<double, 4, 3> W = vertexMap(term.B);
            g.noalias() = weight * P * W.transpose();
            He.noalias() = sandwich<4>(S, W * S.V, weight);
          }
        } else {
          finite = energyGradient(metric, J, psi, P, kappa);
          if (finite) elementDerivatives(term.B, weight, P, nullptr, g, nullptr);
        }
        if (!finite) {
          ++infinite;
          continue;
        }
        energy += weight * psi;
        const auto v = tets.row(term.tet);
        if (nw) {
          // J = F M(w) with F = X_e W_base: dJ/dw_i = F S_i, and the coupling's exact part
          // d(P : X_e W_i)/dX_e = P W_i^T with W_i = vertexMap(B_base S_i).
          const int k = term_order_[idx];
          const double c = weight;
          const Mat3 F = edgeMatrix(X, tets, term.tet) * objective_.baseMatrix(k);
          Eigen::VectorXd& sums = weight_sums[chunk];
          const Eigen::Matrix<double, 4, 3> W = vertexMap(term.B);
          for (int i = 0; i < nw; ++i) {
            D[i] = F * objective_.blendMatrix(k, i);
            sums(i) += c * P.cwiseProduct(D[i]).sum();
            if (!hessian) continue;
            Eigen::Matrix<double, 3, 4> coupling;
            if (kind == HessianKind::Exact) {
              const Vec9 q = HJ * Eigen::Map<const Vec9>(D[i].data());
              Q[i] = Eigen::Map<const Mat3>(q.data());
              const Mat3 Bi = objective_.baseMatrix(k) * objective_.blendMatrix(k, i);
              coupling.noalias() = c * (Q[i] * W.transpose() + P * vertexMap(Bi).transpose());
            } else {
              Q[i] = applySpectral(S, D[i]);
              coupling.noalias() = c * Q[i] * W.transpose();
            }
            for (int j = 0; j <= i; ++j)
              sums(nw + nw * i + j) += c * D[j].cwiseProduct(Q[i]).sum();
            for (int a = 0; a < 4; ++a) blend->xw.block<3, 1>(3 * v(a), i) += coupling.col(a);
          }
        }
        for (int a = 0; a < 4; ++a)
          if (!constrained_[v(a)]) gradient->segment<3>(3 * v(a)) += g.col(a);
        if (hdx) {
          Vec12 de;
          for (int a = 0; a < 4; ++a) de.segment<3>(3 * a) = dx->segment<3>(3 * v(a));
          const Vec12 hd = He * de;
          for (int a = 0; a < 4; ++a) hdx->segment<3>(3 * v(a)) += hd.segment<3>(3 * a);
        }
        if (!hessian) continue;
        const int* blocks = &block_[16 * term.tet];
        for (int a = 0; a < 4; ++a)
          for (int b = 0; b < 4; ++b) {
            const int o = blocks[4 * a + b];
            if (o < 0) continue;
            const int stride = column_nnz_[v(b)];
            for (int q = 0; q < 3; ++q)
              for (int p = 0; p < 3; ++p) values[o + q * stride + p] += He(3 * a + p, 3 * b + q);
          }
      }
    }
  }
  if (infinite) return std::numeric_limits<double>::infinity();
  if (blend) {
    Eigen::VectorXd total = Eigen::VectorXd::Zero(nw + nw * nw);
    for (const Eigen::VectorXd& sums : weight_sums) total += sums;
    blend->gradient = total.head(nw);
    blend->ww.setZero(hessian ? nw : 0, hessian ? nw : 0);
    for (int i = 0; hessian && i < nw; ++i)
      for (int j = 0; j <= i; ++j) blend->ww(i, j) = blend->ww(j, i) = total(nw + nw * i + j);
  }
  if (hessian) {
    int k = 0;
    for (int v = 0; v < nv; ++v) {
      if (!constrained_[v]) continue;
      const int o = identity_[k++], stride = column_nnz_[v];
      for (int q = 0; q < 3; ++q) values[o + q * stride + q] = 1.0;
    }
  }
  return energy;
}

}  // namespace tetdeform
