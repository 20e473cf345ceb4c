// Internal: the linear solves of Newton's method — sparse Cholesky (CHOLMOD supernodal, or
// Eigen's SimplicialLDLT without it) and block-Jacobi preconditioned conjugate gradients.
#pragma once
#include <memory>
#include <string>

#include "assembly.h"

namespace tetdeform {

class LinearSolverBase {
 public:
  virtual ~LinearSolverBase() = default;
  // Solves A x = b. A is lower-stored for Cholesky, full for CG. Returns false on failure.
  // With definite_only, an A that shows itself indefinite (a failed factorization, negative
  // curvature in CG) is a failure; otherwise Cholesky shifts the diagonal and CG stops early.
  virtual bool solve(const SparseMatrix& A, const Eigen::VectorXd& b, Eigen::VectorXd& x,
                     bool definite_only) = 0;
  // True when the solver needs both triangles of A.
  virtual bool needsFull() const = 0;
  virtual std::string name() const = 0;
  int iterations = 0;  // CG iterations of the last solve
};

// Sparse Cholesky with the symbolic analysis done once and reused; a failed factorization
// (semi-definite A) is retried with a growing diagonal shift.
std::unique_ptr<LinearSolverBase> makeCholesky();

// CG to relative residual `tolerance`; stops at negative curvature (for indefinite A, as the
// paper's inexact Newton needs) and returns the iterate so far.
std::unique_ptr<LinearSolverBase> makeConjugateGradient(double tolerance, int max_iterations);

// y = A x for a full-stored symmetric A, parallel over columns.
void symmetricProduct(const SparseMatrix& A, const Eigen::VectorXd& x, Eigen::VectorXd& y);

}  // namespace tetdeform
