// The paper's bar edits (Fig. 3): a 1 x 1 x 4 bar, bottom end anchored, top end the handle.
#pragma once
#include <Eigen/Geometry>
#include <cmath>
#include <string>
#include <vector>

#include "tetdeform/bar.h"
#include "tetdeform/constraints.h"

namespace tetdeform::test {

struct BarEdit {
  std::string name;
  Mat4 transform;  // applied to the handle (top end)
};

// Rotation by `angle` about the line through `point` with direction `axis`.
inline Mat4 rotationAbout(const Vec3& point, const Vec3& axis, double angle) {
  Eigen::Affine3d T = Eigen::Translation3d(point) * Eigen::AngleAxisd(angle, axis.normalized()) *
                      Eigen::Translation3d(-point);
  return T.matrix();
}

inline std::vector<BarEdit> barEdits() {
  const double L = 4.0;
  Mat4 elongate = Mat4::Identity(), squash = Mat4::Identity();
  elongate(2, 3) = 0.375 * L;
  squash(2, 3) = -0.375 * L;
  // Bend by 90 degrees in the y-z plane along an arc of the bar's length: the top face centre
  // goes to the arc's end and turns with its tangent.
  const double r = L / (M_PI / 2);
  Eigen::Affine3d bend = Eigen::Translation3d(0.5, 0.5 + r, r) *
                         Eigen::AngleAxisd(-M_PI / 2, Vec3::UnitX()) *
                         Eigen::Translation3d(-0.5, -0.5, -L);
  const Vec3 top(0.5, 0.5, L);
  return {{"elongate", elongate},
          {"squash", squash},
          {"bend90", bend.matrix()},
          {"twist90", rotationAbout(top, Vec3::UnitZ(), M_PI / 2)},
          {"twist180", rotationAbout(top, Vec3::UnitZ(), M_PI)}};
}

// Anchors the bottom end (z = 0) and moves the top end (z = 4) by the edit's transform.
inline Constraints barConstraints(const TetMesh& bar, const Mat4& transform) {
  Constraints c;
  c.addAnchors(verticesWhere(bar, 2, 0.0), bar.rest());
  c.addHandleTransform(verticesWhere(bar, 2, 4.0), transform);
  return c;
}

}  // namespace tetdeform::test
