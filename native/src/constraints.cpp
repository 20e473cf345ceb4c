#include "tetdeform/constraints.h"

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <stdexcept>
#include <string>

#include "matrix3.h"

namespace tetdeform {

MeshPoint MeshPoint::atVertex(int v) {
  MeshPoint p;
  p.vertex[0] = v;
  p.weight[0] = 1.0;
  return p;
}

Vec3 MeshPoint::position(const Points& X) const {
  Vec3 x = Vec3::Zero();
  for (int k = 0; k < 4; ++k)
    if (vertex[k] >= 0) x += weight[k] * X.row(vertex[k]).transpose();
  return x;
}

namespace {

std::vector<MeshPoint> atVertices(const std::vector<int>& vertices) {
  std::vector<MeshPoint> points;
  points.reserve(vertices.size());
  for (int v : vertices) points.push_back(MeshPoint::atVertex(v));
  return points;
}

void checkTargets(size_t n, const Points& targets) {
  if (static_cast<size_t>(targets.rows()) != n)
    throw std::invalid_argument("constraints: " + std::to_string(n) + " points but " +
                                std::to_string(targets.rows()) + " target rows");
}

}  // namespace

void Constraints::addAnchors(const std::vector<int>& vertices, const Points& start) {
  Points targets(vertices.size(), 3);
  for (size_t i = 0; i < vertices.size(); ++i) {
    if (vertices[i] < 0 || vertices[i] >= start.rows())
      throw std::invalid_argument("constraints: anchor vertex " + std::to_string(vertices[i]) +
                                  " out of range");
    targets.row(i) = start.row(vertices[i]);
  }
  addPoints(atVertices(vertices), targets);
}

void Constraints::addHandle(const std::vector<int>& vertices, const Points& targets) {
  addPoints(atVertices(vertices), targets);
}

void Constraints::addHandleTransform(const std::vector<int>& vertices, const Mat4& to,
                                     const Mat4& from) {
  PointGroup g;
  g.points = atVertices(vertices);
  g.use_transform = true;
  g.from = from;
  g.to = to;
  groups.push_back(std::move(g));
}

void Constraints::addPoints(const std::vector<MeshPoint>& points, const Points& targets) {
  checkTargets(points.size(), targets);
  PointGroup g;
  g.points = points;
  g.targets = targets;
  groups.push_back(std::move(g));
}

void Constraints::addCoordinatePins(const std::vector<CoordinatePin>& coordinates) {
  for (const CoordinatePin& c : coordinates) {
    if (c.vertex < 0 || c.axis < 0 || c.axis > 2)
      throw std::invalid_argument("constraints: coordinate pin (vertex " +
                                  std::to_string(c.vertex) + ", axis " + std::to_string(c.axis) +
                                  ") is invalid");
    pins.push_back(c);
  }
}

int Constraints::numPoints() const {
  int n = 0;
  for (const auto& g : groups) n += static_cast<int>(g.points.size());
  return n;
}

Mat4 interpolateTransform(const Mat4& from, const Mat4& to, double t, const Vec3& pivot) {
  // Polar decomposition M = R S of each linear part; R by slerp, S and translation linearly.
  Mat3 R0, S0, R1, S1;
  polar(from.topLeftCorner<3, 3>(), R0, S0);
  polar(to.topLeftCorner<3, 3>(), R1, S1);
  const Eigen::Quaterniond q = Eigen::Quaterniond(R0).slerp(t, Eigen::Quaterniond(R1));
  Mat4 M = Mat4::Identity();
  M.topLeftCorner<3, 3>() = q.toRotationMatrix() * ((1 - t) * S0 + t * S1);
  auto image = [&](const Mat4& T) -> Vec3 {
    return T.topLeftCorner<3, 3>() * pivot + T.topRightCorner<3, 1>();
  };
  const Vec3 c = (1 - t) * image(from) + t * image(to);
  M.topRightCorner<3, 1>() = c - M.topLeftCorner<3, 3>() * pivot;
  return M;
}

}  // namespace tetdeform
