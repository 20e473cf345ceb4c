#include "box_grid.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

namespace tetdeform::meshing {

namespace {

constexpr double kMaxCellsPerAxis = 1 << 20;  // keeps keys of three axes within 63 bits
// Average cells a box may overlap. Fewer cells per box means more boxes per cell to test;
// more means more memory. 16 keeps both moderate (a box about 1.5 cells a side).
constexpr double kCellsPerBox = 16;

// Expected number of cells of side h that box [lo, hi] overlaps at a random offset.
double cellsOverlapped(const Vec3& lo, const Vec3& hi, double h) {
  return (((hi - lo) / h).array() + 1.0).prod();
}

}  // namespace

double BoxGrid::fitCellSize(const Points& lo, const Points& hi) {
  const Eigen::Index n = lo.rows();
  if (n == 0) return 1;
  const double extent = (hi.colwise().maxCoeff() - lo.colwise().minCoeff()).maxCoeff();
  // Start small against the boxes, or against their spacing for points and tiny boxes.
  double h = std::max(0.25 * (hi - lo).rowwise().maxCoeff().mean(),
                      extent / std::cbrt(static_cast<double>(n)));
  if (!(h > 0)) return 1;
  for (;;) {
    // Boxes spanning more than a double holds overlap infinitely many cells of any size.
    if (!std::isfinite(h)) return std::numeric_limits<double>::max();
    double cells = 0;
    for (Eigen::Index b = 0; b < n; ++b) cells += cellsOverlapped(lo.row(b), hi.row(b), h);
    if (cells <= kCellsPerBox * n) return h;
    h *= 1.25;
  }
}

BoxGrid::BoxGrid(const Points& lo, const Points& hi, double cell_size) {
  const Eigen::Index n = lo.rows();
  if (n == 0) {
    origin_.setZero();
    start_ = {0};
    return;
  }
  origin_ = lo.colwise().minCoeff();
  // Halved: finite points may span more than a double holds (the fuzzer's +-1e308 found it),
  // and an infinite extent made the cell counts inf / inf.
  const Vec3 half = 0.5 * hi.colwise().maxCoeff().transpose() - 0.5 * origin_;
  h_ = std::max(cell_size, half.maxCoeff() / (0.5 * kMaxCellsPerAxis));
  if (!std::isfinite(h_)) h_ = std::numeric_limits<double>::max();
  if (!(h_ > 0)) h_ = 1;
  for (int k = 0; k < 3; ++k) {
    const double cells = 2.0 * (half(k) / h_);  // at most kMaxCellsPerAxis
    dims_[k] = static_cast<std::int64_t>(cells < kMaxCellsPerAxis ? cells : kMaxCellsPerAxis) + 1;
  }

  std::vector<std::pair<std::int64_t, int>> entries;
  entries.reserve(n);
  for (Eigen::Index b = 0; b < n; ++b) {
    const Cell a = cellOf(lo.row(b)), z = cellOf(hi.row(b));
    for (std::int64_t i = a[0]; i <= z[0]; ++i)
      for (std::int64_t j = a[1]; j <= z[1]; ++j)
        for (std::int64_t k = a[2]; k <= z[2]; ++k)
          entries.emplace_back(key({i, j, k}), static_cast<int>(b));
  }
  std::sort(entries.begin(), entries.end());

  items_.resize(entries.size());
  start_.push_back(0);
  for (size_t e = 0; e < entries.size(); ++e) {
    if (e > 0 && entries[e].first != entries[e - 1].first) start_.push_back(static_cast<int>(e));
    if (e == 0 || entries[e].first != entries[e - 1].first) keys_.push_back(entries[e].first);
    items_[e] = entries[e].second;
  }
  start_.push_back(static_cast<int>(entries.size()));
}

BoxGrid::Cell BoxGrid::cellOf(const Vec3& p) const {
  Cell c;
  for (int k = 0; k < 3; ++k) {
    // Clamp before converting so far-away points do not overflow.
    const double x = std::floor((p(k) - origin_(k)) / h_);
    c[k] = static_cast<std::int64_t>(std::clamp(x, -1.0, static_cast<double>(dims_[k])));
  }
  return c;
}

BoxGrid::Cell BoxGrid::occupiedCell(int c) const {
  const std::int64_t key = keys_[c];
  return {key / (dims_[1] * dims_[2]), (key / dims_[2]) % dims_[1], key % dims_[2]};
}

int BoxGrid::find(const Cell& cell) const {
  for (int k = 0; k < 3; ++k)
    if (cell[k] < 0 || cell[k] >= dims_[k]) return -1;
  const auto it = std::lower_bound(keys_.begin(), keys_.end(), key(cell));
  if (it == keys_.end() || *it != key(cell)) return -1;
  return static_cast<int>(it - keys_.begin());
}

}  // namespace tetdeform::meshing
