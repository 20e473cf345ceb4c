#include "tetdeform/embedding.h"

#include <algorithm>
#include <array>
#include <stdexcept>
#include <string>
#include <utility>

#include "tet_locator.h"
#include "tetdeform/tet_mesh.h"

namespace tetdeform {

Embedding embed(const Points& cageV, const Tets& cageT, const Points& P) {
  // TetMesh validates the cage and orients its tets; the locators work on its tets.
  const TetMesh cage(cageV, cageT);
  if (!P.allFinite()) throw std::invalid_argument("embed: non-finite point coordinates");
  const Eigen::Index n = P.rows();
  Embedding e;
  e.tet.resize(n);
  e.bary.resize(n, 4);
  e.vertices.resize(n, 4);
  auto store = [&](Eigen::Index p, const meshing::Location& loc) {
    e.tet[p] = loc.tet;
    e.bary.row(p) = loc.bary;
    e.vertices.row(p) = cage.tets().row(loc.tet);
  };

  const meshing::TetLocator locator(cage);
  std::vector<char> outside(n);
#pragma omp parallel for schedule(dynamic, 1024)
  for (Eigen::Index p = 0; p < n; ++p) {
    const meshing::Location loc = locator.locate(P.row(p));
    outside[p] = loc.tet < 0;
    if (!outside[p]) store(p, loc);
  }
  e.outside = static_cast<int>(std::count(outside.begin(), outside.end(), 1));
  if (e.outside == 0) return e;

  // Only now pay for indexing the cage boundary.
  const meshing::NearestTet nearest(cage);
#pragma omp parallel for schedule(dynamic, 64)
  for (Eigen::Index p = 0; p < n; ++p)
    if (outside[p]) store(p, nearest.nearest(P.row(p)));
  return e;
}

Eigen::SparseMatrix<double, Eigen::RowMajor> Embedding::matrix(int num_cage_vertices) const {
  const Eigen::Index n = bary.rows();
  Eigen::SparseMatrix<double, Eigen::RowMajor> W(n, num_cage_vertices);
  W.resizeNonZeros(4 * n);
  int* outer = W.outerIndexPtr();
  int* inner = W.innerIndexPtr();
  double* value = W.valuePtr();
  for (Eigen::Index p = 0; p < n; ++p) {
    // Compressed rows need their column indices in increasing order.
    std::array<std::pair<int, double>, 4> row;
    for (int k = 0; k < 4; ++k) {
      if (vertices(p, k) < 0 || vertices(p, k) >= num_cage_vertices)
        throw std::out_of_range("Embedding::matrix: cage vertex " + std::to_string(vertices(p, k)) +
                                " out of range for " + std::to_string(num_cage_vertices) +
                                " cage vertices");
      row[k] = {vertices(p, k), bary(p, k)};
    }
    std::sort(row.begin(), row.end());
    outer[p] = static_cast<int>(4 * p);
    for (int k = 0; k < 4; ++k) {
      inner[4 * p + k] = row[k].first;
      value[4 * p + k] = row[k].second;
    }
  }
  outer[n] = static_cast<int>(4 * n);
  return W;
}

void applyEmbedding(const Embedding& e, const Points& cageX, Eigen::Ref<Points> out) {
  const Eigen::Index n = e.bary.rows();
  const Eigen::Index nc = cageX.rows();
  if (out.rows() != n)
    throw std::invalid_argument("applyEmbedding: output has " + std::to_string(out.rows()) +
                                " rows for " + std::to_string(n) + " embedded points");
  // The product W * cageX with W kept as four (vertex, weight) pairs a row: rows are
  // independent and need no index arrays beyond the four vertices, so this runs at memory speed.
  bool bad_index = false;
#pragma omp parallel for schedule(static) reduction(|| : bad_index)
  for (Eigen::Index p = 0; p < n; ++p) {
    Eigen::RowVector3d x = Eigen::RowVector3d::Zero();
    for (int k = 0; k < 4; ++k) {
      const int v = e.vertices(p, k);
      if (v < 0 || v >= nc) {
        bad_index = true;
        continue;
      }
      x += e.bary(p, k) * cageX.row(v);
    }
    out.row(p) = x;
  }
  if (bad_index)
    throw std::out_of_range("applyEmbedding: the embedding refers to cage vertices beyond the " +
                            std::to_string(nc) + " given");
}

Points applyEmbedding(const Embedding& e, const Points& cageX) {
  Points X(e.bary.rows(), 3);
  applyEmbedding(e, cageX, X);
  return X;
}

std::vector<Mat3> vertexGradients(const TetMesh& cage, const Points& cageX) {
  if (cageX.rows() != cage.numVertices())
    throw std::invalid_argument("vertexGradients: " + std::to_string(cageX.rows()) +
                                " positions for " + std::to_string(cage.numVertices()) +
                                " cage vertices");
  const int nt = cage.numTets(), nc = cage.numVertices();
  std::vector<Mat3> weighted(nt);
#pragma omp parallel for schedule(static)
  for (int t = 0; t < nt; ++t)
    weighted[t] = cage.restVolume(t) * (edgeMatrix(cageX, cage.tets(), t) * cage.restInverse(t));
  // Summed in tet order whatever the threads: the same positions give the same surface.
  std::vector<Mat3> F(nc, Mat3::Zero());
  std::vector<double> volume(nc, 0.0);
  for (int t = 0; t < nt; ++t)
    for (int k = 0; k < 4; ++k) {
      F[cage.tets()(t, k)] += weighted[t];
      volume[cage.tets()(t, k)] += cage.restVolume(t);
    }
  for (int v = 0; v < nc; ++v)
    if (volume[v] > 0.0) F[v] /= volume[v];
  return F;
}

void applySmoothEmbedding(const Embedding& e, const TetMesh& cage, const Eigen::VectorXd& smoothness,
                          const Points& cageX, Eigen::Ref<Points> out) {
  const Eigen::Index n = e.bary.rows();
  if (smoothness.size() != cage.numVertices())
    throw std::invalid_argument("applySmoothEmbedding: " + std::to_string(smoothness.size()) +
                                " smoothness values for " + std::to_string(cage.numVertices()) +
                                " cage vertices");
  // vertexGradients checks that cageX is the cage's; applyEmbedding then checks the
  // embedding's vertices against it and out's rows.
  const std::vector<Mat3> F = vertexGradients(cage, cageX);
  applyEmbedding(e, cageX, out);
  const Points& rest = cage.rest();
#pragma omp parallel for schedule(static)
  for (Eigen::Index p = 0; p < n; ++p) {
    Vec3 at = Vec3::Zero();
    double s = 0.0;
    for (int k = 0; k < 4; ++k) {
      at += e.bary(p, k) * rest.row(e.vertices(p, k)).transpose();
      s += e.bary(p, k) * smoothness[e.vertices(p, k)];
    }
    s = std::clamp(s, 0.0, 1.0);  // extrapolated points (outside the cage) too
    if (s == 0.0) continue;
    Vec3 bend = Vec3::Zero();
    for (int k = 0; k < 4; ++k) {
      const int v = e.vertices(p, k);
      bend += e.bary(p, k) * (F[v] * (at - rest.row(v).transpose()));
    }
    out.row(p) += s * bend.transpose();
  }
}

std::vector<MeshPoint> embeddedPoints(const Embedding& e, const std::vector<int>& indices) {
  std::vector<MeshPoint> points;
  points.reserve(indices.size());
  for (const int i : indices) {
    if (i < 0 || i >= e.bary.rows())
      throw std::out_of_range("embeddedPoints: point " + std::to_string(i) + " out of range for " +
                              std::to_string(e.bary.rows()) + " embedded points");
    MeshPoint m;
    for (int k = 0; k < 4; ++k) {
      m.vertex[k] = e.vertices(i, k);
      m.weight[k] = e.bary(i, k);
    }
    points.push_back(m);
  }
  return points;
}

}  // namespace tetdeform
