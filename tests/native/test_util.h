// Helpers shared by the native test suites.
#pragma once
#include <Eigen/Geometry>
#include <random>

#include "tetdeform/types.h"

namespace tetdeform::test {

inline Mat3 randomRotation(std::mt19937& rng) {
  std::normal_distribution<double> n;
  Eigen::Quaterniond q(n(rng), n(rng), n(rng), n(rng));
  return q.normalized().toRotationMatrix();
}

// A random deformation gradient with singular values in [lo, hi] and det > 0.
inline Mat3 randomJ(std::mt19937& rng, double lo = 0.4, double hi = 2.0) {
  std::uniform_real_distribution<double> u(lo, hi);
  return randomRotation(rng) * Vec3(u(rng), u(rng), u(rng)).asDiagonal() * randomRotation(rng);
}

}  // namespace tetdeform::test
