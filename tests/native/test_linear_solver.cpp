// The linear solvers' failure paths: an indefinite matrix is refused quietly (issue 11, item 17:
// CHOLMOD printed "matrix not positive definite" on the console at every exact-Hessian try).
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "../../native/src/linear_solver.h"

using namespace tetdeform;

namespace {

// Lower triangle of the block-diagonal matrix with 3x3 blocks diag(d, 1, 1), n blocks.
SparseMatrix blockDiagonal(int n, double d) {
  std::vector<Eigen::Triplet<double>> t;
  for (int i = 0; i < n; ++i) {
    t.emplace_back(3 * i, 3 * i, d);
    t.emplace_back(3 * i + 1, 3 * i + 1, 1.0);
    t.emplace_back(3 * i + 2, 3 * i + 2, 1.0);
    if (i > 0) t.emplace_back(3 * i, 3 * i - 3, 0.1);
  }
  SparseMatrix A(3 * n, 3 * n);
  A.setFromTriplets(t.begin(), t.end());
  return A;
}

}  // namespace

TEST(LinearSolver, IndefiniteCholeskyFailsQuietlyAndTheShiftFallbackStays) {
  auto cholesky = makeCholesky();
  const SparseMatrix indefinite = blockDiagonal(50, -0.5), definite = blockDiagonal(50, 2.0);
  const Eigen::VectorXd b = Eigen::VectorXd::Ones(150);
  Eigen::VectorXd x;
  testing::internal::CaptureStdout();
  testing::internal::CaptureStderr();
  const bool refused = !cholesky->solve(indefinite, b, x, true);
  const bool shifted = cholesky->solve(indefinite, b, x, false);  // the diagonal shift fallback
  const bool solved = cholesky->solve(definite, b, x, true);
  const std::string out = testing::internal::GetCapturedStdout();
  const std::string err = testing::internal::GetCapturedStderr();
  EXPECT_TRUE(refused);
  EXPECT_TRUE(shifted);
  EXPECT_TRUE(solved);
  EXPECT_LE((SparseMatrix(definite.selfadjointView<Eigen::Lower>()) * x - b).norm(), 1e-10);
  EXPECT_EQ(out, "");
  EXPECT_EQ(err, "");
}
