#include "geometry.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <utility>

namespace tetdeform::meshing {

namespace {

using Vec2 = Eigen::Vector2d;

int sign(double x) { return (x > 0) - (x < 0); }

double orient2d(const Vec2& a, const Vec2& b, const Vec2& c) {
  return (b.x() - a.x()) * (c.y() - a.y()) - (b.y() - a.y()) * (c.x() - a.x());
}

// p lies in the bounding box of segment ab (used once p is known to be collinear with it).
bool inSegmentBox(const Vec2& p, const Vec2& a, const Vec2& b) {
  return p.x() >= std::min(a.x(), b.x()) && p.x() <= std::max(a.x(), b.x()) &&
         p.y() >= std::min(a.y(), b.y()) && p.y() <= std::max(a.y(), b.y());
}

bool segmentsIntersect2d(const Vec2& p, const Vec2& q, const Vec2& a, const Vec2& b) {
  const int o1 = sign(orient2d(p, q, a)), o2 = sign(orient2d(p, q, b));
  const int o3 = sign(orient2d(a, b, p)), o4 = sign(orient2d(a, b, q));
  if (o1 != o2 && o3 != o4) return true;
  // Collinear touching: an endpoint of one segment lies on the other.
  return (o1 == 0 && inSegmentBox(a, p, q)) || (o2 == 0 && inSegmentBox(b, p, q)) ||
         (o3 == 0 && inSegmentBox(p, a, b)) || (o4 == 0 && inSegmentBox(q, a, b));
}

bool pointInTriangle2d(const Vec2& p, const Vec2& a, const Vec2& b, const Vec2& c) {
  const int s1 = sign(orient2d(a, b, p)), s2 = sign(orient2d(b, c, p)),
            s3 = sign(orient2d(c, a, p));
  const bool negative = s1 < 0 || s2 < 0 || s3<0, positive = s1> 0 || s2 > 0 || s3 > 0;
  return !(negative && positive);
}

// Segment pq and triangle abc lying in one plane: test in the coordinate plane where the
// triangle's projection is largest, so the projection keeps its shape.
bool coplanarSegmentHitsTriangle(const Vec3& p, const Vec3& q, const Vec3& a, const Vec3& b,
                                 const Vec3& c) {
  int drop;
  (b - a).cross(c - a).cwiseAbs().maxCoeff(&drop);
  const int u = (drop + 1) % 3, v = (drop + 2) % 3;
  auto flat = [u, v](const Vec3& x) { return Vec2(x(u), x(v)); };
  const Vec2 P = flat(p), Q = flat(q), A = flat(a), B = flat(b), C = flat(c);
  return pointInTriangle2d(P, A, B, C) || pointInTriangle2d(Q, A, B, C) ||
         segmentsIntersect2d(P, Q, A, B) || segmentsIntersect2d(P, Q, B, C) ||
         segmentsIntersect2d(P, Q, C, A);
}

bool segmentHitsTriangle(const Vec3& p, const Vec3& q, const Vec3& a, const Vec3& b,
                         const Vec3& c) {
  const int sp = sign(signedVolume6(a, b, c, p)), sq = sign(signedVolume6(a, b, c, q));
  if (sp == sq && sp != 0) return false;
  if (sp == 0 && sq == 0) return coplanarSegmentHitsTriangle(p, q, a, b, c);
  // The segment reaches the plane; its line pierces the triangle iff it passes every edge
  // on the same side.
  const int s1 = sign(signedVolume6(p, q, a, b));
  const int s2 = sign(signedVolume6(p, q, b, c));
  const int s3 = sign(signedVolume6(p, q, c, a));
  return (s1 >= 0 && s2 >= 0 && s3 >= 0) || (s1 <= 0 && s2 <= 0 && s3 <= 0);
}

// All three points strictly on one side of the plane through (a, b, c).
bool strictlyOneSide(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& p0, const Vec3& p1,
                     const Vec3& p2) {
  const int s0 = sign(signedVolume6(a, b, c, p0));
  return s0 != 0 && sign(signedVolume6(a, b, c, p1)) == s0 &&
         sign(signedVolume6(a, b, c, p2)) == s0;
}

double pointSegmentDistanceSquared(const Vec3& p, const Vec3& a, const Vec3& b) {
  const Vec3 ab = b - a;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (a + t * ab - p).squaredNorm();
}

}  // namespace

double signedVolume6(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
  return (b - a).cross(c - a).dot(d - a);
}

bool trianglesIntersect(const Vec3& a0, const Vec3& a1, const Vec3& a2, const Vec3& b0,
                        const Vec3& b1, const Vec3& b2) {
  if (strictlyOneSide(a0, a1, a2, b0, b1, b2) || strictlyOneSide(b0, b1, b2, a0, a1, a2))
    return false;
  // Two triangles meet iff an edge of one meets the other: the intersection's end points lie
  // on edges (this also covers the coplanar case, including containment).
  return segmentHitsTriangle(a0, a1, b0, b1, b2) || segmentHitsTriangle(a1, a2, b0, b1, b2) ||
         segmentHitsTriangle(a2, a0, b0, b1, b2) || segmentHitsTriangle(b0, b1, a0, a1, a2) ||
         segmentHitsTriangle(b1, b2, a0, a1, a2) || segmentHitsTriangle(b2, b0, a0, a1, a2);
}

bool triangleOverlapsBox(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& center,
                         const Vec3& half) {
  // Separating axis test: box normals, triangle normal, and box axis x triangle edge.
  const Vec3 v[3] = {a - center, b - center, c - center};
  for (int i = 0; i < 3; ++i) {
    const double lo = std::min({v[0](i), v[1](i), v[2](i)});
    const double hi = std::max({v[0](i), v[1](i), v[2](i)});
    if (lo > half(i) || hi < -half(i)) return false;
  }
  auto separates = [&](const Vec3& axis) {
    const double p0 = v[0].dot(axis), p1 = v[1].dot(axis), p2 = v[2].dot(axis);
    const double r = half.dot(axis.cwiseAbs());
    return std::min({p0, p1, p2}) > r || std::max({p0, p1, p2}) < -r;
  };
  const Vec3 edges[3] = {v[1] - v[0], v[2] - v[1], v[0] - v[2]};
  if (separates(edges[0].cross(edges[1]))) return false;
  for (int i = 0; i < 3; ++i)
    for (const Vec3& e : edges)
      if (separates(Vec3::Unit(i).cross(e))) return false;
  return true;
}

double pointTriangleDistanceSquared(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 n = (b - a).cross(c - a);
  const double n2 = n.squaredNorm();
  if (n2 > 0) {
    // Inside the prism over the triangle the closest point is the projection onto the plane.
    const Vec3 q = p - n * (n.dot(p - a) / n2);
    if ((b - a).cross(q - a).dot(n) >= 0 && (c - b).cross(q - b).dot(n) >= 0 &&
        (a - c).cross(q - c).dot(n) >= 0)
      return (p - q).squaredNorm();
  }
  return std::min({pointSegmentDistanceSquared(p, a, b), pointSegmentDistanceSquared(p, b, c),
                   pointSegmentDistanceSquared(p, c, a)});
}

void orientTetsPositively(const Points& X, Tets& T) {
#pragma omp parallel for
  for (Eigen::Index t = 0; t < T.rows(); ++t) {
    const Vec3 x0 = X.row(T(t, 0)), x1 = X.row(T(t, 1)), x2 = X.row(T(t, 2)), x3 = X.row(T(t, 3));
    if (signedVolume6(x0, x1, x2, x3) < 0) std::swap(T(t, 2), T(t, 3));
  }
}

}  // namespace tetdeform::meshing
