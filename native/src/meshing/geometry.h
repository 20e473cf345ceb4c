// Geometric predicates and distances shared by the surface check, the cages and the embedding.
// The triangle intersection tests decide with exact orientation signs (exact_predicates.h), so
// their answers do not depend on rounding or on the scale of the input; the rest is plain double
// arithmetic, exact only away from near-degenerate configurations (its callers tolerate those).
#pragma once
#include "tetdeform/types.h"

namespace tetdeform::meshing {

// Six times the signed volume of tet (a, b, c, d): det[b-a, c-a, d-a].
double signedVolume6(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d);

// True when closed triangles (a0, a1, a2) and (b0, b1, b2) share at least one point.
bool trianglesIntersect(const Vec3& a0, const Vec3& a1, const Vec3& a2, const Vec3& b0,
                        const Vec3& b1, const Vec3& b2);

// True when triangles (a, b, c) and (a, b, d), which share the edge ab, meet off it: they lie in
// one plane with c and d on the same side of ab (one folded onto the other).
bool edgeNeighboursOverlap(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d);

// True when triangles (v, a, b) and (v, c, d), which share the vertex v only, meet elsewhere.
bool vertexNeighboursIntersect(const Vec3& v, const Vec3& a, const Vec3& b, const Vec3& c,
                               const Vec3& d);

// True when closed triangle (a, b, c) meets the closed box center +- half.
bool triangleOverlapsBox(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& center,
                         const Vec3& half);

// Squared distance from p to closed triangle (a, b, c).
double pointTriangleDistanceSquared(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c);

// Reorders tets T (#T by 4) of vertices X (#V by 3) so that det[x1-x0, x2-x0, x3-x0] >= 0.
void orientTetsPositively(const Points& X, Tets& T);

}  // namespace tetdeform::meshing
