// Decoding of libFuzzer bytes into the arrays the native API takes. Coordinates are drawn mostly
// from a coarse grid, so coincident, collinear and coplanar configurations (the ones geometric
// code gets wrong) are common, and sometimes from the whole double range.
#pragma once
#include <fuzzer/FuzzedDataProvider.h>

#include <cmath>
#include <limits>

#include "tetdeform/types.h"

namespace tetdeform::fuzz {

inline double coordinate(FuzzedDataProvider& d) {
  switch (d.ConsumeIntegralInRange<int>(0, 4)) {
    case 0:
      return d.ConsumeIntegralInRange<int>(-4, 4);
    case 1:
      return d.ConsumeIntegralInRange<int>(-16, 16) * 0.125;
    case 2:
      return std::ldexp(d.ConsumeFloatingPointInRange<double>(-1.0, 1.0),
                        d.ConsumeIntegralInRange<int>(-1074, 1023));
    case 3:
      return d.ConsumeFloatingPoint<double>();
    default:
      return d.ConsumeBool() ? std::numeric_limits<double>::quiet_NaN()
                             : std::numeric_limits<double>::infinity();
  }
}

// A factor spanning tiny to huge magnitudes, for scaling whole shapes.
inline double magnitude(FuzzedDataProvider& d) {
  static constexpr double kScales[] = {1.0, 1e-300, 1e-12, 1e-6, 1e6, 1e12, 1e150, 1e300};
  return d.PickValueInArray(kScales);
}

inline Points points(FuzzedDataProvider& d, int max_rows) {
  Points P(d.ConsumeIntegralInRange<int>(0, max_rows), 3);
  for (Eigen::Index i = 0; i < P.size(); ++i) P.data()[i] = coordinate(d);
  return P;
}

// Indices mostly in 0..count-1, sometimes one past either end.
inline int index(FuzzedDataProvider& d, int count) {
  const bool below = d.ConsumeProbability<double>() < 0.02;
  const bool above = d.ConsumeProbability<double>() < 0.02 || count == 0;
  return d.ConsumeIntegralInRange<int>(below ? -1 : 0, above ? count : count - 1);
}

template <typename Table>
Table indexTable(FuzzedDataProvider& d, int max_rows, int count) {
  Table t(d.ConsumeIntegralInRange<int>(0, max_rows), Table::ColsAtCompileTime);
  for (Eigen::Index i = 0; i < t.size(); ++i) t.data()[i] = index(d, count);
  return t;
}

}  // namespace tetdeform::fuzz
