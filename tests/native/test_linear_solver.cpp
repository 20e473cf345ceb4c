// The linear solvers' failure paths: an indefinite matrix is refused quietly (issue 11, item 17:
// CHOLMOD printed "matrix not positive definite" on the console at every exact-Hessian try),
// and the threads CHOLMOD may start (issue 28).
#include <gtest/gtest.h>
#include <omp.h>

#include <filesystem>
#include <string>
#include <thread>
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

// Threads of this process (Linux).
int threadCount() {
  const std::filesystem::directory_iterator tasks("/proc/self/task");
  return static_cast<int>(std::distance(begin(tasks), end(tasks)));
}

}  // namespace

TEST(LinearSolver, CholeskyRunsOnTheCallingThreadAndKeepsItsOpenMPSettings) {
  // Issue 28: CHOLMOD 3 forks a team of 4 (CHOLMOD_OMP_NUM_THREADS, whatever omp_set_num_threads
  // says) for each supernode of more than 1024 entries; a 1-thread morph took twice as long.
  // libgomp keeps a team's threads for the thread that forked it, so a fresh thread shows any.
  const int n = 80;  // a dense n x n matrix: one supernode of 6400 entries
  SparseMatrix A(n, n);
  std::vector<Eigen::Triplet<double>> t;
  for (int j = 0; j < n; ++j)
    for (int i = j; i < n; ++i) t.emplace_back(i, j, i == j ? 2.0 * n : 1.0);
  A.setFromTriplets(t.begin(), t.end());
  int before = 0, after = 0, threads = 0, levels = 0;
  bool solved = false;
  std::thread caller([&] {
    omp_set_num_threads(2);
    omp_set_max_active_levels(3);
    before = threadCount();
    Eigen::VectorXd x;
    solved = makeCholesky()->solve(A, Eigen::VectorXd::Ones(n), x, true);
    after = threadCount();
    threads = omp_get_max_threads();
    levels = omp_get_max_active_levels();
  });
  caller.join();
  EXPECT_TRUE(solved);
  EXPECT_EQ(after, before);
  EXPECT_EQ(threads, 2);
  EXPECT_EQ(levels, 3);
}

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

TEST(LinearSolver, CoarseGridWithABarelySupportedNodeStillPreconditions) {
  // Issue 11, item 15: a grid node reaching its vertex with a tiny trilinear weight made the
  // coarse operator numerically semi-definite; its factorization failed and CG ran on block
  // Jacobi alone. A chain of n vertex blocks (a 1-D stiffness) with aggregates of 20 vertices,
  // plus one node that adds nothing new: 1e-9 times the second aggregate (Ac semi-definite).
  const int n = 400;
  std::vector<Eigen::Triplet<double>> a, p;
  for (int i = 0; i < n; ++i)
    for (int c = 0; c < 3; ++c) {
      a.emplace_back(3 * i + c, 3 * i + c, i == 0 ? 3.0 : 2.0);
      if (i > 0) {
        a.emplace_back(3 * i + c, 3 * i - 3 + c, -1.0);
        a.emplace_back(3 * i - 3 + c, 3 * i + c, -1.0);
      }
      p.emplace_back(3 * i + c, 3 * (i / 20) + c, 1.0);
    }
  const int tiny = 3 * (n / 20);
  for (int i = 20; i < 40; ++i)
    for (int c = 0; c < 3; ++c) p.emplace_back(3 * i + c, tiny + c, 1e-9);
  SparseMatrix A(3 * n, 3 * n), P(3 * n, tiny + 3);
  A.setFromTriplets(a.begin(), a.end());
  P.setFromTriplets(p.begin(), p.end());
  const Eigen::VectorXd b = Eigen::VectorXd::Ones(3 * n);
  Eigen::VectorXd x;
  auto jacobi = makeConjugateGradient(5000), two_level = makeConjugateGradient(5000);
  jacobi->tolerance = two_level->tolerance = 1e-8;
  two_level->setCoarseSpace(P);
  ASSERT_TRUE(jacobi->solve(A, b, x, true));
  ASSERT_TRUE(two_level->solve(A, b, x, true));
  EXPECT_LE((A * x - b).norm(), 1e-7 * b.norm());
  EXPECT_LT(2 * two_level->iterations, jacobi->iterations)
      << two_level->iterations << " against " << jacobi->iterations;
}
