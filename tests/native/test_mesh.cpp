// TetMesh validation and the bar generator.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <limits>
#include <map>

#include "tetdeform/bar.h"
#include "tetdeform/tet_mesh.h"

using namespace tetdeform;

namespace {

Points unitTetPoints() {
  Points V(4, 3);
  V << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1;
  return V;
}

Tets oneTet(int a, int b, int c, int d) {
  Tets T(1, 4);
  T << a, b, c, d;
  return T;
}

void expectThrowWith(const Points& V, const Tets& T, const std::string& needle) {
  try {
    TetMesh m(V, T);
    FAIL() << "expected an exception mentioning '" << needle << "'";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

}  // namespace

TEST(TetMesh, PrecomputesVolumeAndInverse) {
  TetMesh m(unitTetPoints(), oneTet(0, 1, 2, 3));
  EXPECT_NEAR(m.restVolume(0), 1.0 / 6.0, 1e-15);
  EXPECT_TRUE(m.restInverse(0).isIdentity(1e-15));
  EXPECT_EQ(m.flippedCount(), 0);
}

TEST(TetMesh, FixesNegativeOrientation) {
  TetMesh m(unitTetPoints(), oneTet(0, 2, 1, 3));
  EXPECT_EQ(m.flippedCount(), 1);
  EXPECT_GT(edgeMatrix(m.rest(), m.tets(), 0).determinant(), 0.0);
  EXPECT_NEAR(m.restVolume(0), 1.0 / 6.0, 1e-15);
}

TEST(TetMesh, RejectsBadInput) {
  expectThrowWith(unitTetPoints(), oneTet(0, 1, 2, 4), "out of range");
  expectThrowWith(unitTetPoints(), oneTet(0, 1, -1, 3), "out of range");
  expectThrowWith(unitTetPoints(), oneTet(0, 1, 1, 3), "repeats vertex");
  Points nan = unitTetPoints();
  nan(2, 1) = std::numeric_limits<double>::quiet_NaN();
  expectThrowWith(nan, oneTet(0, 1, 2, 3), "non-finite");
  Points flat = unitTetPoints();
  flat(3, 2) = 0.0;
  expectThrowWith(flat, oneTet(0, 1, 2, 3), "zero volume");
  expectThrowWith(Points(0, 3), Tets(0, 4), "no vertices");
}

TEST(Bar, SizesAndVolume) {
  for (int per_cell : {5, 6}) {
    TetMesh bar = makeBar(2, 3, 4, 1.0, 1.5, 2.0, per_cell);
    EXPECT_EQ(bar.numVertices(), 3 * 4 * 5);
    EXPECT_EQ(bar.numTets(), 2 * 3 * 4 * per_cell);
    EXPECT_NEAR(bar.totalRestVolume(), 3.0, 1e-12);
  }
  TetMesh big = makeBarWithTets(10000);
  EXPECT_NEAR(big.numTets(), 10000, 3000);
  EXPECT_EQ(verticesWhere(big, 2, 0.0).size(), verticesWhere(big, 2, 4.0).size());
}

TEST(Bar, FiveTetSplitIsConforming) {
  // Conforming meshes have every interior face shared by exactly two tets: count boundary faces.
  TetMesh bar = makeBar(3, 3, 3, 1, 1, 1, 5);
  std::map<std::array<int, 3>, int> faces;
  for (int t = 0; t < bar.numTets(); ++t)
    for (int skip = 0; skip < 4; ++skip) {
      std::array<int, 3> f;
      int k = 0;
      for (int a = 0; a < 4; ++a)
        if (a != skip) f[k++] = bar.tets()(t, a);
      std::sort(f.begin(), f.end());
      ++faces[f];
    }
  int boundary = 0;
  for (auto& [f, n] : faces) {
    EXPECT_LE(n, 2);
    boundary += n == 1;
  }
  EXPECT_EQ(boundary, 6 * 9 * 2);  // 6 sides, 9 squares each, 2 triangles a square
}
