// Internal: the linear solves of Newton's method — sparse Cholesky (CHOLMOD supernodal, or
// Eigen's SimplicialLDLT without it) and block-Jacobi preconditioned conjugate gradients.
#pragma once
#include <memory>
#include <string>
#include <vector>

#include "assembly.h"

namespace tetdeform {

class LinearSolverBase {
 public:
  virtual ~LinearSolverBase() = default;
  // Solves A X = B, column by column with one factorization (or preconditioner). A is
  // lower-stored for Cholesky, full for CG. Returns false on failure. With definite_only, an A
  // that shows itself indefinite (a failed factorization, negative curvature in CG) is a
  // failure; otherwise Cholesky shifts the diagonal and CG stops early.
  virtual bool solve(const SparseMatrix& A, const Eigen::MatrixXd& B, Eigen::MatrixXd& X,
                     bool definite_only) = 0;
  // The same for one right-hand side.
  bool solve(const SparseMatrix& A, const Eigen::VectorXd& b, Eigen::VectorXd& x,
             bool definite_only) {
    Eigen::MatrixXd X;
    const bool ok = solve(A, Eigen::MatrixXd(b), X, definite_only);
    x = X.col(0);
    return ok;
  }
  // Solves the bordered system [A C; C^T D] [x; y] = [b; c] (C #rows(A) by n, D n by n):
  // learning's positions and blend weights. By default through the Schur complement
  // D - C^T A^-1 C (n + 1 solves with one factorization of A); with definite_only an indefinite
  // complement is a failure, else it is shifted until it factors.
  virtual bool solveBordered(const SparseMatrix& A, const Eigen::MatrixXd& C,
                             const Eigen::MatrixXd& D, const Eigen::VectorXd& b,
                             const Eigen::VectorXd& c, Eigen::VectorXd& x, Eigen::VectorXd& y,
                             bool definite_only);
  // True when the solver needs both triangles of A.
  virtual bool needsFull() const = 0;
  virtual std::string name() const = 0;
  // A coarse space P (3 #V by 3 #coarse) for CG's two-level preconditioner; Cholesky ignores it.
  virtual void setCoarseSpace(SparseMatrix P) { (void)P; }
  int iterations = 0;       // CG iterations of the last solve (all its columns)
  double tolerance = 1e-4;  // CG's relative residual; Cholesky ignores it
};

// Trilinear interpolation from a regular grid over the bounding box of X (#V by 3) with about
// #free / 64 nodes, per coordinate: P (3 #V by 3 #nodes), zero rows for fixed vertices, nodes no
// free vertex uses dropped. The coarse space of CG's two-level preconditioner.
SparseMatrix gridCoarseSpace(const Points& X, const std::vector<char>& fixed);

// The coarse operator P^T A P (its lower triangle) of a fixed coarse space P, for matrices A of
// one pattern: the pattern of A P and of the product is worked out once (again only when A's
// pattern changes), then each compute() is one plain loop per coarse column, in parallel. It
// makes the same sums in the same order as Eigen's Pt * (A * P), so the values are the same to
// the last bit. On the 98k-tet bar edit (1 thread) the analysis took 0.035 s and each rebuild
// (two a solve) 0.023 s, against 0.2-0.4 s for Eigen's product, which works its pattern out
// each time.
class GalerkinProduct {
 public:
  GalerkinProduct() = default;
  explicit GalerkinProduct(SparseMatrix P);
  // Lower triangle of P^T A P (A square, rows(A) == rows(P), full-stored or not: what is
  // stored is what is multiplied, as in Eigen's product).
  const SparseMatrix& compute(const SparseMatrix& A);
  const SparseMatrix& P() const { return P_; }
  const SparseMatrix& Pt() const { return Pt_; }

 private:
  // The patterns of A P and of the product's lower triangle.
  void analyze(const SparseMatrix& A);
  SparseMatrix P_, Pt_, Ac_;
  // Rows of column d of A P: r .. r + step_ - 1 for each r in ap_rows_[ap_start_[d] ..
  // ap_start_[d + 1]), ascending.
  std::vector<int> ap_start_, ap_rows_;
  int step_ = 1;
  std::vector<int> outer_, inner_;  // A's pattern the analysis is for
};

// Sparse Cholesky with the symbolic analysis done once and reused; a failed factorization
// (semi-definite A) is retried with a growing diagonal shift.
std::unique_ptr<LinearSolverBase> makeCholesky();

// One matrix factored once and solved against many right-hand sides (MeshIK's constant
// position block): the same Cholesky as makeCholesky().
class Factorization {
 public:
  virtual ~Factorization() = default;
  // Factors A (lower triangle read); with definite_only no shift is tried. False on failure.
  virtual bool factor(const SparseMatrix& A, bool definite_only) = 0;
  // A^-1 B for every column of B with the last successful factorization.
  virtual Eigen::MatrixXd solveFactored(const Eigen::MatrixXd& B) const = 0;
};
std::unique_ptr<Factorization> makeFactorization();

// CG to relative residual `tolerance` (a member, set per solve); stops at negative curvature (for
// indefinite A, as the paper's inexact Newton needs) and returns the iterate so far. The
// preconditioner is 3x3 block Jacobi, plus a coarse-grid correction P (P^T A P)^-1 P^T when a
// coarse space is set and P^T A P factors (additive two-level).
std::unique_ptr<LinearSolverBase> makeConjugateGradient(int max_iterations);

// True when A is made of full 3x3 blocks, as every matrix of the solver is.
bool hasBlockStructure(const SparseMatrix& A);

// y = A x for a full-stored symmetric A, parallel over columns; `blocks` (hasBlockStructure(A))
// takes the 3x3-block path.
void symmetricProduct(const SparseMatrix& A, const Eigen::VectorXd& x, Eigen::VectorXd& y,
                      bool blocks);

}  // namespace tetdeform
