// Small closed and open triangle meshes generated for the meshing and embedding tests.
#pragma once
#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <map>
#include <utility>
#include <vector>

#include "tetdeform/types.h"

namespace tetdeform::shapes {

struct Surface {
  Points V;
  Triangles F;
};

// Axis-aligned box [lo, hi], 8 vertices and 12 outward-facing triangles.
inline Surface cube(const Vec3& lo = Vec3::Zero(), const Vec3& hi = Vec3::Ones()) {
  Surface s;
  s.V.resize(8, 3);
  for (int i = 0; i < 8; ++i)
    s.V.row(i) << (i & 1 ? hi.x() : lo.x()), (i & 2 ? hi.y() : lo.y()), (i & 4 ? hi.z() : lo.z());
  s.F.resize(12, 3);
  s.F << 0, 2, 3, 0, 3, 1,  // z = lo
      4, 5, 7, 4, 7, 6,     // z = hi
      0, 1, 5, 0, 5, 4,     // y = lo
      2, 6, 7, 2, 7, 3,     // y = hi
      0, 4, 6, 0, 6, 2,     // x = lo
      1, 3, 7, 1, 7, 5;     // x = hi
  return s;
}

// Unit sphere: an icosahedron with each triangle split into four `levels` times.
inline Surface icosphere(int levels) {
  const double t = (1 + std::sqrt(5.0)) / 2;
  std::vector<Vec3> v = {{-1, t, 0},  {1, t, 0},  {-1, -t, 0}, {1, -t, 0}, {0, -1, t},  {0, 1, t},
                         {0, -1, -t}, {0, 1, -t}, {t, 0, -1},  {t, 0, 1},  {-t, 0, -1}, {-t, 0, 1}};
  std::vector<std::array<int, 3>> f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                       {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                       {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                       {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (Vec3& p : v) p.normalize();
  for (int level = 0; level < levels; ++level) {
    std::map<std::pair<int, int>, int> midpoint;
    auto mid = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      auto it = midpoint.find(key);
      if (it != midpoint.end()) return it->second;
      v.push_back((v[a] + v[b]).normalized());
      return midpoint[key] = static_cast<int>(v.size()) - 1;
    };
    std::vector<std::array<int, 3>> g;
    for (const auto& [a, b, c] : f) {
      const int ab = mid(a, b), bc = mid(b, c), ca = mid(c, a);
      g.insert(g.end(), {{a, ab, ca}, {b, bc, ab}, {c, ca, bc}, {ab, bc, ca}});
    }
    f = std::move(g);
  }
  Surface s;
  s.V.resize(v.size(), 3);
  for (size_t i = 0; i < v.size(); ++i) s.V.row(i) = v[i];
  s.F.resize(f.size(), 3);
  for (size_t i = 0; i < f.size(); ++i) s.F.row(i) << f[i][0], f[i][1], f[i][2];
  return s;
}

// Sphere of radius r as Blender's primitive_uv_sphere_add makes it: `rings` bands of `segments`
// quads from pole to pole, the poles single vertices with triangle fans, each quad split into
// two triangles. Vertex 0 is the north pole (z = r), the last one the south pole.
inline Surface uvSphere(int segments, int rings, double r = 1.0) {
  Surface s;
  const int nv = segments * (rings - 1) + 2;
  s.V.resize(nv, 3);
  s.V.row(0) << 0, 0, r;
  s.V.row(nv - 1) << 0, 0, -r;
  for (int i = 1; i < rings; ++i)
    for (int j = 0; j < segments; ++j) {
      const double theta = M_PI * i / rings, phi = 2 * M_PI * j / segments;
      s.V.row(1 + (i - 1) * segments + j) << r * std::sin(theta) * std::cos(phi),
          r * std::sin(theta) * std::sin(phi), r * std::cos(theta);
    }
  auto ring = [&](int i, int j) { return 1 + (i - 1) * segments + (j % segments); };
  s.F.resize(2 * segments * (rings - 1), 3);
  int f = 0;
  for (int j = 0; j < segments; ++j) {
    s.F.row(f++) << 0, ring(1, j), ring(1, j + 1);
    s.F.row(f++) << nv - 1, ring(rings - 1, j + 1), ring(rings - 1, j);
    for (int i = 1; i + 1 < rings; ++i) {
      s.F.row(f++) << ring(i, j), ring(i + 1, j), ring(i + 1, j + 1);
      s.F.row(f++) << ring(i, j), ring(i + 1, j + 1), ring(i, j + 1);
    }
  }
  return s;
}

// Torus around the z axis, tube radius r at distance R, nu by nv quads split into triangles.
inline Surface torus(double R, double r, int nu, int nv) {
  Surface s;
  s.V.resize(nu * nv, 3);
  s.F.resize(2 * nu * nv, 3);
  const double two_pi = 2 * M_PI;
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      const double u = two_pi * i / nu, w = two_pi * j / nv;
      s.V.row(i * nv + j) << (R + r * std::cos(w)) * std::cos(u),
          (R + r * std::cos(w)) * std::sin(u), r * std::sin(w);
      const int a = i * nv + j, b = ((i + 1) % nu) * nv + j, c = ((i + 1) % nu) * nv + (j + 1) % nv,
                d = i * nv + (j + 1) % nv;
      s.F.row(2 * a) << a, b, c;
      s.F.row(2 * a + 1) << a, c, d;
    }
  return s;
}

// Box [lo, hi] whose sides are grids of n(x, y, z) quads, each split into two triangles,
// outward-facing: a subdivided bar as Blender models one.
inline Surface gridBox(const Vec3& lo, const Vec3& hi, const std::array<int, 3>& n) {
  Surface s;
  std::map<std::array<int, 3>, int> index;  // lattice point -> vertex
  std::vector<Vec3> v;
  auto vertex = [&](const std::array<int, 3>& p) {
    auto it = index.find(p);
    if (it != index.end()) return it->second;
    v.push_back(
        lo + (hi - lo).cwiseProduct(Vec3(p[0], p[1], p[2]).cwiseQuotient(Vec3(n[0], n[1], n[2]))));
    return index[p] = static_cast<int>(v.size()) - 1;
  };
  std::vector<std::array<int, 3>> f;
  for (int axis = 0; axis < 3; ++axis)
    for (int side = 0; side < 2; ++side) {
      const int u = (axis + 1) % 3, w = (axis + 2) % 3;
      for (int i = 0; i < n[u]; ++i)
        for (int j = 0; j < n[w]; ++j) {
          std::array<int, 4> q;
          const int corner[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
          for (int k = 0; k < 4; ++k) {
            std::array<int, 3> p{};
            p[axis] = side * n[axis];
            p[u] = i + corner[k][0];
            p[w] = j + corner[k][1];
            q[k] = vertex(p);
          }
          // (u, w, axis) is right-handed: counterclockwise in (u, w) faces +axis.
          if (side == 0) std::swap(q[1], q[3]);
          f.push_back({q[0], q[1], q[2]});
          f.push_back({q[0], q[2], q[3]});
        }
    }
  s.V.resize(v.size(), 3);
  for (size_t i = 0; i < v.size(); ++i) s.V.row(i) = v[i];
  s.F.resize(f.size(), 3);
  for (size_t i = 0; i < f.size(); ++i) s.F.row(i) << f[i][0], f[i][1], f[i][2];
  return s;
}

// Prism around the z axis between z = 0 and z = height: regular n-gons of the given radius
// joined by n quads split in two, each n-gon end fan-triangulated from its first vertex (Blender's
// cylinder with n-gon ends, triangulated), outward-facing. Vertices 0..n-1 bottom, n..2n-1 top.
inline Surface prism(int n, double radius, double height) {
  Surface s;
  s.V.resize(2 * n, 3);
  for (int i = 0; i < n; ++i) {
    const double phi = 2 * M_PI * i / n;
    s.V.row(i) << radius * std::cos(phi), radius * std::sin(phi), 0;
    s.V.row(n + i) << radius * std::cos(phi), radius * std::sin(phi), height;
  }
  s.F.resize(2 * n + 2 * (n - 2), 3);
  int f = 0;
  for (int i = 0; i < n; ++i) {
    const int j = (i + 1) % n;
    s.F.row(f++) << i, j, n + j;
    s.F.row(f++) << i, n + j, n + i;
  }
  for (int i = 1; i + 1 < n; ++i) {
    s.F.row(f++) << 0, i + 1, i;          // bottom, facing -z
    s.F.row(f++) << n, n + i, n + i + 1;  // top, facing +z
  }
  return s;
}

// The surface as Blender hands it over: turned by R with the result stored in float32 (as a mesh
// keeps coordinates once a rotation is applied), then multiplied by scale in double (an unapplied
// object scale taken into world lengths).
inline Surface placed(Surface s, const Mat3& R, double scale) {
  for (Eigen::Index i = 0; i < s.V.rows(); ++i) {
    const Vec3 p = R * Vec3(s.V.row(i));
    for (int k = 0; k < 3; ++k) s.V(i, k) = static_cast<double>(static_cast<float>(p(k))) * scale;
  }
  return s;
}

// Both surfaces in one mesh (indices of b shifted past a's vertices).
inline Surface merge(const Surface& a, const Surface& b) {
  Surface s;
  s.V.resize(a.V.rows() + b.V.rows(), 3);
  s.V << a.V, b.V;
  s.F.resize(a.F.rows() + b.F.rows(), 3);
  s.F << a.F, (b.F.array() + static_cast<int>(a.V.rows())).matrix();
  return s;
}

// Volume enclosed by a closed, consistently oriented surface (divergence theorem).
inline double enclosedVolume(const Surface& s) {
  double v = 0;
  for (Eigen::Index f = 0; f < s.F.rows(); ++f)
    v += Vec3(s.V.row(s.F(f, 0))).dot(Vec3(s.V.row(s.F(f, 1))).cross(Vec3(s.V.row(s.F(f, 2)))));
  return v / 6;
}

}  // namespace tetdeform::shapes
