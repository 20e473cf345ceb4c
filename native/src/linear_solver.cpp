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

// OpenBLAS, when it is the BLAS behind CHOLMOD, can be told to stay on one thread: measured
// here, its threads on the many small supernodes made a factorization 3x (quiet machine) to 30x
// (busy machine) slower. Weak, so any other BLAS links too.
extern "C" void openblas_set_num_threads(int) __attribute__((weak));

namespace tetdeform {

// True when A is made of full 3x3 blocks: the three columns of each vertex have the same rows,
// in aligned triples (every matrix the assembler and the constraint reduction build).
bool hasBlockStructure(const SparseMatrix& A) {
  if (A.cols() % 3) return false;
  const int* outer = A.outerIndexPtr();
  const int* inner = A.innerIndexPtr();
  for (int j = 0; j < A.cols() / 3; ++j) {
    const int n = outer[3 * j + 1] - outer[3 * j];
    if (n % 3 || outer[3 * j + 2] - outer[3 * j + 1] != n ||
        outer[3 * j + 3] - outer[3 * j + 2] != n)
      return false;
    for (int k = 0; k < n; k += 3) {
      const int r = inner[outer[3 * j] + k];
      if (r % 3 || inner[outer[3 * j] + k + 2] != r + 2 || inner[outer[3 * j + 1] + k] != r ||
          inner[outer[3 * j + 2] + k] != r)
        return false;
    }
  }
  return true;
}

void symmetricProduct(const SparseMatrix& A, const Eigen::VectorXd& x, Eigen::VectorXd& y,
                      bool blocks) {
  y.resize(A.rows());
  const int* outer = A.outerIndexPtr();
  const int* inner = A.innerIndexPtr();
  const double* val = A.valuePtr();
  if (blocks) {
    // Column group j of a symmetric matrix is its row group j: y_j = sum_i A_ij^T x_i, one
    // index and one load of x_i per 3x3 block instead of per entry.
    const int nb = static_cast<int>(A.cols() / 3);
#pragma omp parallel for schedule(static) if (nb >= kParallelMinimum / 3)
    for (int j = 0; j < nb; ++j) {
      const double *c0 = val + outer[3 * j], *c1 = val + outer[3 * j + 1],
                   *c2 = val + outer[3 * j + 2];
      const int* rows = inner + outer[3 * j];
      const int n = outer[3 * j + 1] - outer[3 * j];
      double y0 = 0.0, y1 = 0.0, y2 = 0.0;
      for (int k = 0; k < n; k += 3) {
        const double* xi = x.data() + rows[k];
        y0 += c0[k] * xi[0] + c0[k + 1] * xi[1] + c0[k + 2] * xi[2];
        y1 += c1[k] * xi[0] + c1[k + 1] * xi[1] + c1[k + 2] * xi[2];
        y2 += c2[k] * xi[0] + c2[k + 1] * xi[1] + c2[k + 2] * xi[2];
      }
      y[3 * j] = y0;
      y[3 * j + 1] = y1;
      y[3 * j + 2] = y2;
    }
    return;
  }
  const int n = static_cast<int>(A.cols());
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
  Cholesky() {
    if (openblas_set_num_threads) openblas_set_num_threads(1);
  }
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
  explicit ConjugateGradient(int max_it) : max_it_(max_it) {}
  bool solve(const SparseMatrix& A, const Eigen::VectorXd& b, Eigen::VectorXd& x,
             bool definite_only) override {
    const BlockJacobi M(A);
    const bool blocks = hasBlockStructure(A);
    x.setZero(b.size());
    Eigen::VectorXd r = b, z, p, Ap;
    M.apply(r, z);
    p = z;
    double rz = r.dot(z);
    const double stop = tolerance * b.norm();
    iterations = 0;
    for (int it = 0; it < max_it_ && r.norm() > stop; ++it) {
      symmetricProduct(A, p, Ap, blocks);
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
  int max_it_;
};

}  // namespace

std::unique_ptr<LinearSolverBase> makeCholesky() { return std::make_unique<Cholesky>(); }

std::unique_ptr<LinearSolverBase> makeConjugateGradient(int max_iterations) {
  return std::make_unique<ConjugateGradient>(max_iterations);
}

}  // namespace tetdeform
