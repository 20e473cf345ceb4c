// A validated tetrahedral mesh with its rest-shape quantities precomputed.
#pragma once
#include <vector>

#include "tetdeform/types.h"

namespace tetdeform {

// Rest positions (#V by 3) and tets (#T by 4), positively oriented after construction.
class TetMesh {
 public:
  // Validates and takes the mesh. Throws std::invalid_argument naming the first problem:
  // an index out of range, a repeated index in a tet, a non-finite coordinate, a zero-volume tet.
  // Negatively oriented tets are fixed by swapping their last two vertices (see flippedCount()).
  TetMesh(Points rest, Tets tets);

  int numVertices() const { return static_cast<int>(rest_.rows()); }
  int numTets() const { return static_cast<int>(tets_.rows()); }
  const Points& rest() const { return rest_; }
  const Tets& tets() const { return tets_; }
  // Number of tets that were given negatively oriented and reordered.
  int flippedCount() const { return flipped_; }
  // Rest edge-matrix inverse A(e)^-1 of tet t, A = [v2-v1, v3-v1, v4-v1].
  const Mat3& restInverse(int t) const { return rest_inverse_[t]; }
  // Rest volume |e| = det A(e) / 6 of tet t.
  double restVolume(int t) const { return volume_[t]; }
  double totalRestVolume() const { return total_volume_; }
  // Smallest rest volume below which a tet is rejected as degenerate, relative to the bounding box.
  static constexpr double kDegenerateRelativeVolume = 1e-14;

 private:
  Points rest_;
  Tets tets_;
  std::vector<Mat3> rest_inverse_;
  std::vector<double> volume_;
  double total_volume_ = 0.0;
  int flipped_ = 0;
};

// Edge matrix [x1-x0, x2-x0, x3-x0] of tet t in positions X.
Mat3 edgeMatrix(const Points& X, const Tets& tets, int t);

}  // namespace tetdeform
