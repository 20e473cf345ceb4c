// A uniform grid of cubic cells over axis-aligned boxes that stores only the occupied cells, so
// a thin surface in a large bounding box costs memory for the cells it touches only.
#pragma once
#include <algorithm>
#include <array>
#include <cstdint>
#include <vector>

#include "tetdeform/types.h"

namespace tetdeform::meshing {

class BoxGrid {
 public:
  using Cell = std::array<std::int64_t, 3>;

  // Registers box b = [lo.row(b), hi.row(b)] (both #B by 3) in every cell it overlaps. The
  // cell side is cell_size, enlarged if needed so that no axis has more than 2^20 cells.
  BoxGrid(const Points& lo, const Points& hi, double cell_size);

  // A cell side near the boxes' size: grown until a box overlaps 16 cells on average (so a
  // few huge boxes cannot blow up the grid).
  static double fitCellSize(const Points& lo, const Points& hi);

  // Cell containing p; may lie outside [0, dims) when p is outside the boxes' hull.
  Cell cellOf(const Vec3& p) const;
  const Cell& dims() const { return dims_; }
  double cellSize() const { return h_; }

  // Occupied cells, in key order, and the boxes registered in occupied cell c.
  int numOccupied() const { return static_cast<int>(keys_.size()); }
  Cell occupiedCell(int c) const;
  const int* begin(int c) const { return items_.data() + start_[c]; }
  const int* end(int c) const { return items_.data() + start_[c + 1]; }

  // Index of cell among the occupied ones, or -1 (also for cells outside the grid).
  int find(const Cell& cell) const;

  // Calls f(box) for each box registered in a cell meeting [lo, hi]; a box overlapping several
  // of those cells is reported once per cell.
  template <class F>
  void forEachNear(const Vec3& lo, const Vec3& hi, F&& f) const {
    Cell a = cellOf(lo), b = cellOf(hi);
    for (int k = 0; k < 3; ++k) {
      a[k] = std::max<std::int64_t>(a[k], 0);
      b[k] = std::min<std::int64_t>(b[k], dims_[k] - 1);
    }
    for (std::int64_t i = a[0]; i <= b[0]; ++i)
      for (std::int64_t j = a[1]; j <= b[1]; ++j)
        for (std::int64_t k = a[2]; k <= b[2]; ++k) {
          const int c = find({i, j, k});
          if (c < 0) continue;
          for (const int* it = begin(c); it != end(c); ++it) f(*it);
        }
  }

 private:
  std::int64_t key(const Cell& cell) const {
    return (cell[0] * dims_[1] + cell[1]) * dims_[2] + cell[2];
  }

  Vec3 origin_;
  double h_ = 1;
  Cell dims_{{1, 1, 1}};
  std::vector<std::int64_t> keys_;  // sorted keys of the occupied cells
  std::vector<int> start_;          // #occupied + 1 offsets into items_
  std::vector<int> items_;          // box indices, grouped by cell
};

}  // namespace tetdeform::meshing
