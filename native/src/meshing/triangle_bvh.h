// A bounding volume hierarchy over triangles answering nearest-triangle queries, so points far
// from a mesh cost a logarithmic search rather than a scan.
#pragma once
#include <utility>
#include <vector>

#include "tetdeform/types.h"

namespace tetdeform::meshing {

class TriangleBvh {
 public:
  // Triangles F (#F by 3) over vertices V (#V by 3); both must outlive the tree.
  TriangleBvh(const Points& V, const Triangles& F);

  // Index of the triangle nearest to p (-1 without triangles) and its squared distance.
  std::pair<int, double> nearest(const Vec3& p) const;

 private:
  struct Node {
    Vec3 lo, hi;
    int left = -1, right = -1;  // children, or -1 for a leaf
    int begin = 0, end = 0;     // a leaf's range in order_
  };
  int build(int begin, int end);
  double distanceSquared(int f, const Vec3& p) const;

  const Points& V_;
  const Triangles& F_;
  std::vector<int> order_;  // triangle indices, leaves hold contiguous ranges
  std::vector<Node> nodes_;
};

}  // namespace tetdeform::meshing
