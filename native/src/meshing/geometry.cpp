#include "geometry.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <utility>

#include "exact_predicates.h"

namespace tetdeform::meshing {

namespace {

// p lies in the bounding box of segment ab (used once p is known to be collinear with it).
bool inSegmentBox(const Vec2& p, const Vec2& a, const Vec2& b) {
  return p.x() >= std::min(a.x(), b.x()) && p.x() <= std::max(a.x(), b.x()) &&
         p.y() >= std::min(a.y(), b.y()) && p.y() <= std::max(a.y(), b.y());
}

// Closed segments pq and ab meet, given the orientation signs o1 = (p, q, a), o2 = (p, q, b),
// o3 = (a, b, p) and o4 = (a, b, q).
bool segmentsIntersect2d(const Vec2& p, const Vec2& q, const Vec2& a, const Vec2& b, int o1, int o2,
                         int o3, int o4) {
  if (o1 != o2 && o3 != o4) return true;
  // Collinear touching: an endpoint of one segment lies on the other.
  return (o1 == 0 && inSegmentBox(a, p, q)) || (o2 == 0 && inSegmentBox(b, p, q)) ||
         (o3 == 0 && inSegmentBox(p, a, b)) || (o4 == 0 && inSegmentBox(q, a, b));
}

// A point is in or on a triangle when its orientation signs against the three edges do not
// disagree.
bool insideBySides(int s0, int s1, int s2) {
  const bool negative = s0 < 0 || s1 < 0 || s2<0, positive = s0> 0 || s1 > 0 || s2 > 0;
  return !(negative && positive);
}

// Closed segment (m = 2) or triangle (m = 3) p and triangle t in one plane meet: a corner of
// one lies in the other, or an edge of p crosses an edge of t. Each orientation is taken once.
bool coplanarMeet(const Vec2* p, int m, const Vec2* t) {
  int side[3][3];  // side[i][e]: corner i of p against edge e of t
  for (int i = 0; i < m; ++i) {
    for (int e = 0; e < 3; ++e) side[i][e] = orient2dSign(t[e], t[(e + 1) % 3], p[i]);
    if (insideBySides(side[i][0], side[i][1], side[i][2])) return true;
  }
  const int p_edges = m == 2 ? 1 : 3;
  int back[3][3];  // back[k][e]: corner e of t against edge k of p
  for (int k = 0; k < p_edges; ++k)
    for (int e = 0; e < 3; ++e) back[k][e] = orient2dSign(p[k], p[(k + 1) % m], t[e]);
  if (m == 3)
    for (int e = 0; e < 3; ++e)
      if (insideBySides(back[0][e], back[1][e], back[2][e])) return true;
  for (int k = 0; k < p_edges; ++k)
    for (int e = 0; e < 3; ++e)
      if (segmentsIntersect2d(p[k], p[(k + 1) % m], t[e], t[(e + 1) % 3], back[k][e],
                              back[k][(e + 1) % 3], side[k][e], side[(k + 1) % m][e]))
        return true;
  return false;
}

// Points in the plane of triangle (a, b, c) seen in the coordinate plane where the triangle's
// projection is largest: an affine bijection of that plane, so it keeps every incidence.
class Flattening {
 public:
  Flattening(const Vec3& a, const Vec3& b, const Vec3& c) {
    int drop;
    (b - a).cross(c - a).cwiseAbs().maxCoeff(&drop);
    u_ = (drop + 1) % 3;
    v_ = (drop + 2) % 3;
  }
  Vec2 operator()(const Vec3& x) const { return Vec2(x(u_), x(v_)); }

 private:
  int u_, v_;
};

// Closed segment pq meets closed triangle abc, given sp = orient3dSign(a, b, c, p) and sq.
bool segmentHitsTriangle(const Vec3& p, const Vec3& q, const Vec3& a, const Vec3& b, const Vec3& c,
                         int sp, int sq) {
  if (sp == sq && sp != 0) return false;
  if (sp == 0 && sq == 0) {
    const Flattening flat(a, b, c);
    const Vec2 segment[2] = {flat(p), flat(q)}, triangle[3] = {flat(a), flat(b), flat(c)};
    return coplanarMeet(segment, 2, triangle);
  }
  // The segment reaches the plane; its line pierces the triangle iff it passes every edge
  // on the same side.
  const int s1 = orient3dSign(p, q, a, b);
  const int s2 = orient3dSign(p, q, b, c);
  const int s3 = orient3dSign(p, q, c, a);
  return (s1 >= 0 && s2 >= 0 && s3 >= 0) || (s1 <= 0 && s2 <= 0 && s3 <= 0);
}

bool boxesOverlap(const Vec3& lo1, const Vec3& hi1, const Vec3& lo2, const Vec3& hi2) {
  return (lo1.array() <= hi2.array()).all() && (lo2.array() <= hi1.array()).all();
}

bool strictlyOneSide(const int s[3]) { return s[0] != 0 && s[1] == s[0] && s[2] == s[0]; }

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
  const Vec3* a[3] = {&a0, &a1, &a2};
  const Vec3* b[3] = {&b0, &b1, &b2};
  int sb[3], sa[3];  // b's corners against a's plane, and a's against b's
  for (int i = 0; i < 3; ++i) sb[i] = orient3dSign(a0, a1, a2, *b[i]);
  if (strictlyOneSide(sb)) return false;
  if (sb[0] == 0 && sb[1] == 0 && sb[2] == 0) {
    const Flattening flat(a0, a1, a2);
    const Vec2 A[3] = {flat(a0), flat(a1), flat(a2)}, B[3] = {flat(b0), flat(b1), flat(b2)};
    return coplanarMeet(B, 3, A);
  }
  for (int i = 0; i < 3; ++i) sa[i] = orient3dSign(b0, b1, b2, *a[i]);
  if (strictlyOneSide(sa)) return false;
  // Two triangles meet iff an edge of one meets the other: the intersection's end points lie
  // on edges.
  for (int k = 0; k < 3; ++k) {
    const int l = (k + 1) % 3;
    if (segmentHitsTriangle(*a[k], *a[l], b0, b1, b2, sa[k], sa[l]) ||
        segmentHitsTriangle(*b[k], *b[l], a0, a1, a2, sb[k], sb[l]))
      return true;
  }
  return false;
}

bool edgeNeighboursOverlap(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
  // Off their common plane the two triangles meet the other's plane on the line ab only.
  if (orient3dSign(a, b, c, d) != 0) return false;
  const Flattening flat(a, b, c);
  const int side_c = orient2dSign(flat(a), flat(b), flat(c));
  return side_c != 0 && orient2dSign(flat(a), flat(b), flat(d)) == side_c;
}

bool vertexNeighboursIntersect(const Vec3& v, const Vec3& a, const Vec3& b, const Vec3& c,
                               const Vec3& d) {
  // Their intersection is convex and holds v; when it holds more, one of its corners other
  // than v lies on the edge of one triangle opposite v and in the other triangle. An edge
  // whose bounding box misses the other triangle's cannot be that edge (most neighbours).
  const bool ab_near = boxesOverlap(a.cwiseMin(b), a.cwiseMax(b), v.cwiseMin(c).cwiseMin(d),
                                    v.cwiseMax(c).cwiseMax(d));
  const bool cd_near = boxesOverlap(c.cwiseMin(d), c.cwiseMax(d), v.cwiseMin(a).cwiseMin(b),
                                    v.cwiseMax(a).cwiseMax(b));
  if (!ab_near && !cd_near) return false;
  const int sc = orient3dSign(v, a, b, c), sd = orient3dSign(v, a, b, d);
  if (sc == 0 && sd == 0) {
    const Flattening flat(v, a, b);
    const Vec2 f[3] = {flat(v), flat(a), flat(b)}, g[3] = {flat(v), flat(c), flat(d)};
    return (ab_near && coplanarMeet(f + 1, 2, g)) || (cd_near && coplanarMeet(g + 1, 2, f));
  }
  return (cd_near && segmentHitsTriangle(c, d, v, a, b, sc, sd)) ||
         (ab_near &&
          segmentHitsTriangle(a, b, v, c, d, orient3dSign(v, c, d, a), orient3dSign(v, c, d, b)));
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
