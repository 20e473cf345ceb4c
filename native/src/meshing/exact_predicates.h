// Exact signs of orientation determinants, so that the surface check's intersection tests give
// the same answer at any scale and never take a rounding error for a crossing. A floating-point
// filter (inline: it decides nearly every call) answers when its error bound allows; otherwise
// the determinant is summed exactly as an expansion (a sum of doubles kept without rounding).
// Exact while no product of three coordinates underflows or overflows: callers with arbitrary
// input scale it by a power of two first (which changes no sign).
#pragma once
#include <cmath>

#include "tetdeform/types.h"

namespace tetdeform::meshing {

using Vec2 = Eigen::Vector2d;

// Sign (-1, 0 or 1) of det[b-a, c-a, d-a] summed exactly (the filter's fallback).
int exactOrient3dSign(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d);

// Sign (-1, 0 or 1) of det[b-a, c-a] summed exactly (the filter's fallback).
int exactOrient2dSign(const Vec2& a, const Vec2& b, const Vec2& c);

// Sign (-1, 0 or 1) of det[b-a, c-a, d-a], i.e. of signedVolume6(a, b, c, d) evaluated exactly.
inline int orient3dSign(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
  const Vec3 u = b - a, v = c - a, w = d - a;
  const double det = u.x() * (v.y() * w.z() - v.z() * w.y()) +
                     u.y() * (v.z() * w.x() - v.x() * w.z()) +
                     u.z() * (v.x() * w.y() - v.y() * w.x());
  // Each of the six terms of det passes through at most 8 roundings (3 differences, 2 products,
  // 3 sums), so the error is below 8.1 eps times the sum of the terms' magnitudes; 16 eps
  // (2^-49) leaves room for the rounding of that sum itself.
  const Vec3 au = u.cwiseAbs(), av = v.cwiseAbs(), aw = w.cwiseAbs();
  const double magnitude = au.x() * (av.y() * aw.z() + av.z() * aw.y()) +
                           au.y() * (av.z() * aw.x() + av.x() * aw.z()) +
                           au.z() * (av.x() * aw.y() + av.y() * aw.x());
  const double bound = magnitude * 0x1p-49;
  if (det > bound) return 1;
  if (det < -bound) return -1;
  return exactOrient3dSign(a, b, c, d);
}

// Sign (-1, 0 or 1) of det[b-a, c-a] evaluated exactly: 1 when a, b, c turn counterclockwise.
inline int orient2dSign(const Vec2& a, const Vec2& b, const Vec2& c) {
  const Vec2 u = b - a, v = c - a;
  const double det = u.x() * v.y() - u.y() * v.x();
  // At most 4 roundings per term (2 differences, a product, the difference): 8 eps is safe.
  const double bound = (std::abs(u.x() * v.y()) + std::abs(u.y() * v.x())) * 0x1p-50;
  if (det > bound) return 1;
  if (det < -bound) return -1;
  return exactOrient2dSign(a, b, c);
}

}  // namespace tetdeform::meshing
