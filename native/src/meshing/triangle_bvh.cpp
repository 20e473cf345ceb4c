#include "triangle_bvh.h"

#include <algorithm>
#include <limits>
#include <numeric>

#include "geometry.h"

namespace tetdeform::meshing {

namespace {

constexpr int kLeafSize = 4;

double boxDistanceSquared(const Vec3& lo, const Vec3& hi, const Vec3& p) {
  return (lo - p).cwiseMax(p - hi).cwiseMax(0).squaredNorm();
}

}  // namespace

TriangleBvh::TriangleBvh(const Points& V, const Triangles& F) : V_(V), F_(F), order_(F.rows()) {
  std::iota(order_.begin(), order_.end(), 0);
  if (!order_.empty()) {
    nodes_.reserve(2 * order_.size() / kLeafSize + 1);
    build(0, static_cast<int>(order_.size()));
  }
}

int TriangleBvh::build(int begin, int end) {
  const int id = static_cast<int>(nodes_.size());
  nodes_.emplace_back();
  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  Vec3 center_lo = lo, center_hi = hi;
  for (int i = begin; i < end; ++i)
    for (int k = 0; k < 3; ++k) {
      const Vec3 x = V_.row(F_(order_[i], k));
      lo = lo.cwiseMin(x);
      hi = hi.cwiseMax(x);
    }
  auto center = [this](int f) {
    return Vec3((V_.row(F_(f, 0)) + V_.row(F_(f, 1)) + V_.row(F_(f, 2))) / 3);
  };
  for (int i = begin; i < end; ++i) {
    center_lo = center_lo.cwiseMin(center(order_[i]));
    center_hi = center_hi.cwiseMax(center(order_[i]));
  }
  nodes_[id].lo = lo;
  nodes_[id].hi = hi;
  if (end - begin <= kLeafSize) {
    nodes_[id].begin = begin;
    nodes_[id].end = end;
    return id;
  }
  // Median split along the axis where the triangle centres spread most.
  int axis;
  (center_hi - center_lo).maxCoeff(&axis);
  const int mid = (begin + end) / 2;
  std::nth_element(order_.begin() + begin, order_.begin() + mid, order_.begin() + end,
                   [&](int a, int b) { return center(a)(axis) < center(b)(axis); });
  const int left = build(begin, mid);
  const int right = build(mid, end);
  nodes_[id].left = left;
  nodes_[id].right = right;
  return id;
}

double TriangleBvh::distanceSquared(int f, const Vec3& p) const {
  return pointTriangleDistanceSquared(p, V_.row(F_(f, 0)), V_.row(F_(f, 1)), V_.row(F_(f, 2)));
}

std::pair<int, double> TriangleBvh::nearest(const Vec3& p) const {
  int best = -1;
  double best_d = std::numeric_limits<double>::infinity();
  if (nodes_.empty()) return {best, best_d};
  // Depth first, nearer child first, skipping boxes farther than the best triangle so far.
  std::vector<std::pair<double, int>> stack = {
      {boxDistanceSquared(nodes_[0].lo, nodes_[0].hi, p), 0}};
  while (!stack.empty()) {
    const auto [box_d, id] = stack.back();
    stack.pop_back();
    // Points some 1e154 away overflow every squared distance to infinity: then the first
    // triangle reached is taken (all are equally "near"), never none.
    if (best >= 0 && box_d >= best_d) continue;
    const Node& node = nodes_[id];
    if (node.left < 0) {
      for (int i = node.begin; i < node.end; ++i) {
        const double d = distanceSquared(order_[i], p);
        if (best < 0 || d < best_d) {
          best_d = d;
          best = order_[i];
        }
      }
      continue;
    }
    const Node &l = nodes_[node.left], &r = nodes_[node.right];
    const double dl = boxDistanceSquared(l.lo, l.hi, p), dr = boxDistanceSquared(r.lo, r.hi, p);
    // Pushed last is visited first.
    if (dl < dr) {
      stack.emplace_back(dr, node.right);
      stack.emplace_back(dl, node.left);
    } else {
      stack.emplace_back(dl, node.left);
      stack.emplace_back(dr, node.right);
    }
  }
  return {best, best_d};
}

}  // namespace tetdeform::meshing
