#include "tetdeform/bar.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace tetdeform {

namespace {

// Corner c (bits x, y, z) of the cell (i, j, k) in a grid with (nx+1)(ny+1)(nz+1) vertices.
int corner(int i, int j, int k, int c, int nx, int ny) {
  const int x = i + (c & 1), y = j + ((c >> 1) & 1), z = k + ((c >> 2) & 1);
  return x + (nx + 1) * (y + (ny + 1) * z);
}

// Kuhn split: six tets around the diagonal 0-7; every cell the same, so faces match.
constexpr int kSix[6][4] = {{0, 1, 3, 7}, {0, 1, 5, 7}, {0, 2, 3, 7},
                            {0, 2, 6, 7}, {0, 4, 5, 7}, {0, 4, 6, 7}};
// Five-tet split; mirrored in odd cells so the face diagonals of neighbours agree.
constexpr int kFiveEven[5][4] = {
    {0, 1, 2, 4}, {1, 3, 2, 7}, {1, 4, 5, 7}, {2, 6, 4, 7}, {1, 2, 4, 7}};
constexpr int kFiveOdd[5][4] = {
    {1, 0, 3, 5}, {0, 2, 3, 6}, {0, 4, 5, 6}, {3, 5, 6, 7}, {0, 3, 5, 6}};

}  // namespace

TetMesh makeBar(int nx, int ny, int nz, double sx, double sy, double sz, int tets_per_cell) {
  if (nx < 1 || ny < 1 || nz < 1) throw std::invalid_argument("makeBar: cell counts must be >= 1");
  if (tets_per_cell != 5 && tets_per_cell != 6)
    throw std::invalid_argument("makeBar: tets_per_cell must be 5 or 6");
  Points V((nx + 1) * (ny + 1) * (nz + 1), 3);
  for (int z = 0; z <= nz; ++z)
    for (int y = 0; y <= ny; ++y)
      for (int x = 0; x <= nx; ++x)
        V.row(x + (nx + 1) * (y + (ny + 1) * z)) << sx * x / nx, sy * y / ny, sz * z / nz;

  Tets T(static_cast<Eigen::Index>(nx) * ny * nz * tets_per_cell, 4);
  int t = 0;
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        const bool odd = (i + j + k) & 1;
        for (int s = 0; s < tets_per_cell; ++s, ++t)
          for (int a = 0; a < 4; ++a) {
            const int c =
                tets_per_cell == 6 ? kSix[s][a] : (odd ? kFiveOdd[s][a] : kFiveEven[s][a]);
            T(t, a) = corner(i, j, k, c, nx, ny);
          }
      }
  return TetMesh(std::move(V), std::move(T));  // orients every tet positively
}

TetMesh makeBarWithTets(int tets, int tets_per_cell) {
  // Cells of size h: (1/h)^2 * (4/h) * tets_per_cell = tets.
  const double h = std::cbrt(4.0 * tets_per_cell / std::max(tets, 1));
  const int n = std::max(1, static_cast<int>(std::lround(1.0 / h)));
  return makeBar(n, n, 4 * n, 1.0, 1.0, 4.0, tets_per_cell);
}

std::vector<int> verticesWhere(const TetMesh& mesh, int axis, double value, double tol) {
  std::vector<int> out;
  for (int i = 0; i < mesh.numVertices(); ++i)
    if (std::abs(mesh.rest()(i, axis) - value) <= tol) out.push_back(i);
  return out;
}

std::vector<int> boxSurfaceVertices(const TetMesh& mesh, double tol) {
  const Vec3 lo = mesh.rest().colwise().minCoeff(), hi = mesh.rest().colwise().maxCoeff();
  std::vector<int> out;
  for (int i = 0; i < mesh.numVertices(); ++i) {
    const Vec3 x = mesh.rest().row(i).transpose();
    if (((x - lo).cwiseAbs().minCoeff() <= tol) || ((hi - x).cwiseAbs().minCoeff() <= tol))
      out.push_back(i);
  }
  return out;
}

Points twistAboutVertical(const Points& X, double degrees, double length, double cx, double cy) {
  Points Y = X;
  for (int i = 0; i < X.rows(); ++i) {
    const double a = degrees * M_PI / 180.0 * X(i, 2) / length;
    const double x = X(i, 0) - cx, y = X(i, 1) - cy;
    Y(i, 0) = cx + std::cos(a) * x - std::sin(a) * y;
    Y(i, 1) = cy + std::sin(a) * x + std::cos(a) * y;
  }
  return Y;
}

Points bendBar(const Points& X, double length, double turn, bool elbow) {
  auto theta = [&](double z) {
    if (!elbow) return turn * z / length;
    const double s = std::clamp((z / length - 0.25) / 0.5, 0.0, 1.0);
    return turn * s * s * (3 - 2 * s);
  };
  Points Y = X;
  for (int v = 0; v < X.rows(); ++v) {
    // The centre line c(z) = integral of (sin theta, cos theta), by the midpoint rule.
    const int steps = 400;
    double cy = 0.0, cz = 0.0;
    for (int k = 0; k < steps; ++k) {
      const double a = theta((k + 0.5) * X(v, 2) / steps);
      cy += std::sin(a) * X(v, 2) / steps;
      cz += std::cos(a) * X(v, 2) / steps;
    }
    const double a = theta(X(v, 2)), u = X(v, 1) - 0.5;
    Y(v, 1) = 0.5 + cy + u * std::cos(a);
    Y(v, 2) = cz - u * std::sin(a);
  }
  return Y;
}

}  // namespace tetdeform
