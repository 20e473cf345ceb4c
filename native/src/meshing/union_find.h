// Disjoint sets over 0..n-1 whose representative is always the smallest member.
#pragma once
#include <numeric>
#include <vector>

namespace tetdeform::meshing {

class UnionFind {
 public:
  explicit UnionFind(int n) : parent_(n) { std::iota(parent_.begin(), parent_.end(), 0); }

  // Smallest member of the set containing x.
  int find(int x) {
    while (parent_[x] != x) x = parent_[x] = parent_[parent_[x]];
    return x;
  }
  // Merges the sets of a and b.
  void unite(int a, int b) {
    a = find(a);
    b = find(b);
    if (a < b) parent_[b] = a;
    if (b < a) parent_[a] = b;
  }

 private:
  std::vector<int> parent_;
};

}  // namespace tetdeform::meshing
