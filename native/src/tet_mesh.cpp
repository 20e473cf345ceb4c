#include "tetdeform/tet_mesh.h"

#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>

namespace tetdeform {

Mat3 edgeMatrix(const Points& X, const Tets& tets, int t) {
  const auto v = tets.row(t);
  Mat3 D;
  for (int k = 0; k < 3; ++k) D.col(k) = (X.row(v(k + 1)) - X.row(v(0))).transpose();
  return D;
}

namespace {

[[noreturn]] void fail(const std::string& what) { throw std::invalid_argument("TetMesh: " + what); }

void checkCoordinates(const Points& rest) {
  for (int i = 0; i < rest.rows(); ++i)
    if (!rest.row(i).allFinite())
      fail("vertex " + std::to_string(i) + " has a non-finite coordinate");
}

void checkIndices(const Tets& tets, int nv) {
  for (int t = 0; t < tets.rows(); ++t) {
    for (int a = 0; a < 4; ++a) {
      const int v = tets(t, a);
      if (v < 0 || v >= nv)
        fail("tet " + std::to_string(t) + " has vertex index " + std::to_string(v) +
             " out of range [0, " + std::to_string(nv) + ")");
      for (int b = 0; b < a; ++b)
        if (tets(t, b) == v)
          fail("tet " + std::to_string(t) + " repeats vertex index " + std::to_string(v));
    }
  }
}

}  // namespace

TetMesh::TetMesh(Points rest, Tets tets) : rest_(std::move(rest)), tets_(std::move(tets)) {
  if (rest_.rows() == 0) fail("no vertices");
  if (tets_.rows() == 0) fail("no tets");
  checkCoordinates(rest_);
  checkIndices(tets_, numVertices());

  // A tet is flat when its volume is tiny against the mesh's own scale, not an absolute number.
  const double diag = (rest_.colwise().maxCoeff() - rest_.colwise().minCoeff()).norm();
  const double min_volume = kDegenerateRelativeVolume * diag * diag * diag;

  const int nt = numTets();
  rest_inverse_.resize(nt);
  volume_.resize(nt);
  for (int t = 0; t < nt; ++t) {
    Mat3 A = edgeMatrix(rest_, tets_, t);
    double det = A.determinant();
    if (std::abs(det) / 6.0 <= min_volume)
      fail("tet " + std::to_string(t) + " has zero volume (" + std::to_string(det / 6.0) + ")");
    if (det < 0) {
      std::swap(tets_(t, 2), tets_(t, 3));
      A.col(1).swap(A.col(2));
      det = -det;
      ++flipped_;
    }
    rest_inverse_[t] = A.inverse();
    volume_[t] = det / 6.0;
    total_volume_ += volume_[t];
  }
}

}  // namespace tetdeform
