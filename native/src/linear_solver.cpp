#include "linear_solver.h"

#include <Eigen/Cholesky>

#include "parallel.h"
#ifdef TETDEFORM_HAVE_CHOLMOD
#include <Eigen/CholmodSupport>
#else
#include <Eigen/SparseCholesky>
#endif
#include <cmath>
#include <vector>

namespace tetdeform {

void symmetricProduct(const SparseMatrix& A, const Eigen::VectorXd& x, Eigen::VectorXd& y) {
  y.resize(A.rows());
  const int n = static_cast<int>(A.cols());
  const int* outer = A.outerIndexPtr();
  const int* inner = A.innerIndexPtr();
  const double* val = A.valuePtr();
#pragma omp parallel for schedule(static) if (n >= kParallelMinimum)
  for (int c = 0; c < n; ++c) {  // column c of a symmetric matrix is its row c
    double s = 0.0;
    for (int k = outer[c]; k < outer[c + 1]; ++k) s += val[k] * x[inner[k]];
    y[c] = s;
  }
}

namespace {

class Cholesky : public LinearSolverBase {
 public:
  bool solve(const SparseMatrix& A, const Eigen::VectorXd& b, Eigen::VectorXd& x,
             bool definite_only) override {
    if (!analyzed_ || A.nonZeros() != nnz_) {
      llt_.analyzePattern(A);
      analyzed_ = true;
      nnz_ = A.nonZeros();
    }
    double shift = 0.0;
    const double scale = A.diagonal().cwiseAbs().maxCoeff();
    for (int attempt = 0; attempt < (definite_only ? 1 : 12); ++attempt) {
      setShift(shift);
      llt_.factorize(A);
      if (llt_.info() == Eigen::Success) {
        x = llt_.solve(b);
        if (x.allFinite()) return true;
      }
      shift = shift == 0.0 ? 1e-10 * scale : shift * 10.0;
    }
    return false;
  }
  bool needsFull() const override { return false; }
  std::string name() const override {
#ifdef TETDEFORM_HAVE_CHOLMOD
    return "cholmod";
#else
    return "ldlt";
#endif
  }

 private:
#ifdef TETDEFORM_HAVE_CHOLMOD
  using Factor = Eigen::CholmodSupernodalLLT<SparseMatrix, Eigen::Lower>;
  void setShift(double s) { llt_.setShift(s); }
#else
  using Factor = Eigen::SimplicialLDLT<SparseMatrix, Eigen::Lower>;
  void setShift(double s) { llt_.setShift(s); }
#endif
  Factor llt_;
  bool analyzed_ = false;
  Eigen::Index nnz_ = 0;
};

// Inverses of the 3x3 diagonal blocks of A (unknowns grouped by three).
class BlockJacobi {
 public:
  explicit BlockJacobi(const SparseMatrix& A) : inv_(A.rows() / 3) {
    const int nb = static_cast<int>(A.rows() / 3);
#pragma omp parallel for schedule(static) if (nb >= kParallelMinimum)
    for (int v = 0; v < nb; ++v) {
      Mat3 D = Mat3::Zero();
      for (int c = 0; c < 3; ++c)
        for (SparseMatrix::InnerIterator it(A, 3 * v + c); it; ++it)
          if (it.row() / 3 == v) D(it.row() % 3, c) = it.value();
      Eigen::LLT<Mat3> llt(D);
      if (llt.info() == Eigen::Success) {
        inv_[v] = llt.solve(Mat3::Identity());
      } else {  // indefinite block (paper mode): fall back to the absolute diagonal
        const Vec3 d = D.diagonal().cwiseAbs().cwiseMax(1e-300);
        inv_[v] = d.cwiseInverse().asDiagonal();
      }
    }
  }
  void apply(const Eigen::VectorXd& r, Eigen::VectorXd& z) const {
    z.resize(r.size());
    const int nb = static_cast<int>(inv_.size());
#pragma omp parallel for schedule(static) if (nb >= kParallelMinimum)
    for (int v = 0; v < nb; ++v) z.segment<3>(3 * v) = inv_[v] * r.segment<3>(3 * v);
  }

 private:
  std::vector<Mat3> inv_;
};

class ConjugateGradient : public LinearSolverBase {
 public:
  ConjugateGradient(double tol, int max_it) : tol_(tol), max_it_(max_it) {}
  bool solve(const SparseMatrix& A, const Eigen::VectorXd& b, Eigen::VectorXd& x,
             bool definite_only) override {
    const BlockJacobi M(A);
    x.setZero(b.size());
    Eigen::VectorXd r = b, z, p, Ap;
    M.apply(r, z);
    p = z;
    double rz = r.dot(z);
    const double stop = tol_ * b.norm();
    iterations = 0;
    for (int it = 0; it < max_it_ && r.norm() > stop; ++it) {
      symmetricProduct(A, p, Ap);
      const double curvature = p.dot(Ap);
      if (!(curvature > 0.0)) {  // negative curvature: keep the iterate so far, or give up
        if (definite_only) return false;
        break;
      }
      const double alpha = rz / curvature;
      x += alpha * p;
      r -= alpha * Ap;
      M.apply(r, z);
      const double rz_new = r.dot(z);
      p = z + (rz_new / rz) * p;
      rz = rz_new;
      iterations = it + 1;
    }
    return x.allFinite();
  }
  bool needsFull() const override { return true; }
  std::string name() const override { return "cg"; }

 private:
  double tol_;
  int max_it_;
};

}  // namespace

std::unique_ptr<LinearSolverBase> makeCholesky() { return std::make_unique<Cholesky>(); }

std::unique_ptr<LinearSolverBase> makeConjugateGradient(double tolerance, int max_iterations) {
  return std::make_unique<ConjugateGradient>(tolerance, max_iterations);
}

}  // namespace tetdeform
