// Positional constraints: anchors, handles, and linear point constraints (points given as
// weighted sums of vertices, e.g. a dense object's vertex through its cage embedding).
#pragma once
#include <array>
#include <vector>

#include "tetdeform/types.h"

namespace tetdeform {

// A point of the mesh as a weighted sum of up to four vertices (unused slots have vertex -1).
struct MeshPoint {
  std::array<int, 4> vertex{{-1, -1, -1, -1}};
  std::array<double, 4> weight{{0.0, 0.0, 0.0, 0.0}};
  // The vertex v itself.
  static MeshPoint atVertex(int v);
  // Position of the point in X (#V by 3).
  Vec3 position(const Points& X) const;
};

// Points that are moved together: to explicit targets along straight lines, or by an affine
// transform (then the path interpolates the transform, so a 180 degree twist is reachable).
struct PointGroup {
  std::vector<MeshPoint> points;
  // #points by 3 final positions; ignored when use_transform.
  Points targets;
  // Final position of point p is to * rest(p); the path runs from `from` to `to`.
  bool use_transform = false;
  Mat4 from = Mat4::Identity();
  Mat4 to = Mat4::Identity();
};

// One coordinate (axis 0, 1, 2 = x, y, z) of a vertex, held at its start value. A 3-2-1 set of
// them removes the rigid motions of an energy that has no other constraints (interpolation.h).
struct CoordinatePin {
  int vertex = 0;
  int axis = 0;
};

// All the constraints of one solve. Every point must end at its target.
struct Constraints {
  std::vector<PointGroup> groups;
  std::vector<CoordinatePin> pins;

  // Vertices that stay where they are in the start positions.
  void addAnchors(const std::vector<int>& vertices, const Points& start);
  // Vertices moved to targets (#vertices by 3) along straight lines.
  void addHandle(const std::vector<int>& vertices, const Points& targets);
  // Vertices moved by an affine transform of their rest positions (path interpolates it).
  void addHandleTransform(const std::vector<int>& vertices, const Mat4& to,
                          const Mat4& from = Mat4::Identity());
  // General points (#points) moved to targets (#points by 3).
  void addPoints(const std::vector<MeshPoint>& points, const Points& targets);

  // Single coordinates held at their start values.
  void addCoordinatePins(const std::vector<CoordinatePin>& coordinates);

  int numPoints() const;
};

// Interpolates affine transforms about pivot: rotation by quaternion slerp, stretch and the
// pivot's image linearly, so a rotation about the pivot stays a rotation about it on the way.
Mat4 interpolateTransform(const Mat4& from, const Mat4& to, double t,
                          const Vec3& pivot = Vec3::Zero());

}  // namespace tetdeform
