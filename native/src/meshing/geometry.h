// Geometric predicates and distances shared by the surface check, the cages and the embedding.
// Plain double arithmetic: sign tests are exact only away from near-degenerate configurations,
// which is what the callers need (they report or tolerate those).
#pragma once
#include "tetdeform/types.h"

namespace tetdeform::meshing {

// Six times the signed volume of tet (a, b, c, d): det[b-a, c-a, d-a].
double signedVolume6(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d);

// True when closed triangles (a0, a1, a2) and (b0, b1, b2) share at least one point.
bool trianglesIntersect(const Vec3& a0, const Vec3& a1, const Vec3& a2, const Vec3& b0,
                        const Vec3& b1, const Vec3& b2);

// True when closed triangle (a, b, c) meets the closed box center +- half.
bool triangleOverlapsBox(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& center,
                         const Vec3& half);

// Squared distance from p to closed triangle (a, b, c).
double pointTriangleDistanceSquared(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c);

// Reorders tets T (#T by 4) of vertices X (#V by 3) so that det[x1-x0, x2-x0, x3-x0] >= 0.
void orientTetsPositively(const Points& X, Tets& T);

}  // namespace tetdeform::meshing
