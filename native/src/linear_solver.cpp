#include "linear_solver.h"

#include <omp.h>

#include <Eigen/Cholesky>

#include "parallel.h"
#ifdef TETDEFORM_HAVE_CHOLMOD
#include <Eigen/CholmodSupport>
#else
#include <Eigen/SparseCholesky>
#endif
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <cmath>
#include <functional>
#include <memory>
#include <vector>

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

GalerkinProduct::GalerkinProduct(SparseMatrix P) : P_(std::move(P)) {
  P_.makeCompressed();
  Pt_ = P_.transpose();
}

void GalerkinProduct::analyze(const SparseMatrix& A) {
  outer_.assign(A.outerIndexPtr(), A.outerIndexPtr() + A.cols() + 1);
  inner_.assign(A.innerIndexPtr(), A.innerIndexPtr() + A.nonZeros());
  const int nc = static_cast<int>(P_.cols());
  const int *p_outer = P_.outerIndexPtr(), *p_inner = P_.innerIndexPtr();
  const int *t_outer = Pt_.outerIndexPtr(), *t_inner = Pt_.innerIndexPtr();
  // A made of 3x3 blocks (the solver's matrices): its rows come in aligned triples of one
  // pattern, so the first of each stands for three; finding and storing a third as many rows
  // made the analysis 2.9x faster on the 98k-tet bar (0.10 s to 0.035).
  step_ = hasBlockStructure(A) ? 3 : 1;
  std::vector<int> mark(A.rows(), -1), coarse_mark(nc, -1), lower;
  std::vector<int> ac_outer(nc + 1, 0), ac_inner;
  ap_start_.assign(1, 0);
  ap_rows_.clear();
  for (int d = 0; d < nc; ++d) {
    const size_t first = ap_rows_.size();
    for (int q = p_outer[d]; q < p_outer[d + 1]; ++q)
      for (int k = outer_[p_inner[q]]; k < outer_[p_inner[q] + 1]; k += step_)
        if (mark[inner_[k]] != d) {
          mark[inner_[k]] = d;
          ap_rows_.push_back(inner_[k]);
        }
    std::sort(ap_rows_.begin() + first, ap_rows_.end());
    ap_start_.push_back(static_cast<int>(ap_rows_.size()));
    lower.clear();
    for (size_t q = first; q < ap_rows_.size(); ++q)
      for (int i = ap_rows_[q]; i < ap_rows_[q] + step_; ++i)
        for (int r = t_outer[i]; r < t_outer[i + 1]; ++r)
          if (const int c = t_inner[r]; c >= d && coarse_mark[c] != d) {
            coarse_mark[c] = d;
            lower.push_back(c);
          }
    std::sort(lower.begin(), lower.end());
    ac_inner.insert(ac_inner.end(), lower.begin(), lower.end());
    ac_outer[d + 1] = static_cast<int>(ac_inner.size());
  }
  Ac_.resize(nc, nc);
  Ac_.resizeNonZeros(static_cast<Eigen::Index>(ac_inner.size()));
  std::copy(ac_outer.begin(), ac_outer.end(), Ac_.outerIndexPtr());
  std::copy(ac_inner.begin(), ac_inner.end(), Ac_.innerIndexPtr());
}

const SparseMatrix& GalerkinProduct::compute(const SparseMatrix& A) {
  if (!A.isCompressed()) {
    SparseMatrix compressed = A;
    compressed.makeCompressed();
    return compute(compressed);
  }
  if (outer_.size() != static_cast<size_t>(A.cols() + 1) ||
      inner_.size() != static_cast<size_t>(A.nonZeros()) ||
      !std::equal(outer_.begin(), outer_.end(), A.outerIndexPtr()) ||
      !std::equal(inner_.begin(), inner_.end(), A.innerIndexPtr()))
    analyze(A);
  const int nc = static_cast<int>(P_.cols());
  const int *a_outer = A.outerIndexPtr(), *a_inner = A.innerIndexPtr();
  const double* a_val = A.valuePtr();
  const int *p_outer = P_.outerIndexPtr(), *p_inner = P_.innerIndexPtr();
  const double* p_val = P_.valuePtr();
  const int *t_outer = Pt_.outerIndexPtr(), *t_inner = Pt_.innerIndexPtr();
  const double* t_val = Pt_.valuePtr();
  const int *c_outer = Ac_.outerIndexPtr(), *c_inner = Ac_.innerIndexPtr();
  double* c_val = Ac_.valuePtr();
  // Eigen's order: column d of A P sums A(:, j) P(j, d) over j ascending, then column d of the
  // product sums Pt(:, i) (A P)(i, d) over i ascending; both accumulate in dense columns.
  const bool parallel = ap_rows_.size() * step_ >= 16 * static_cast<size_t>(kParallelMinimum);
#pragma omp parallel if (parallel)
  {
    std::vector<double> ap(A.rows(), 0.0), ac(nc, 0.0);
#pragma omp for schedule(dynamic, 8)
    for (int d = 0; d < nc; ++d) {
      for (int q = p_outer[d]; q < p_outer[d + 1]; ++q) {
        const int j = p_inner[q];
        const double w = p_val[q];
        for (int k = a_outer[j]; k < a_outer[j + 1]; ++k) ap[a_inner[k]] += a_val[k] * w;
      }
      for (int q = ap_start_[d]; q < ap_start_[d + 1]; ++q)
        for (int i = ap_rows_[q]; i < ap_rows_[q] + step_; ++i) {
          const double y = ap[i];
          ap[i] = 0.0;
          for (int r = t_outer[i]; r < t_outer[i + 1]; ++r)
            if (t_inner[r] >= d) ac[t_inner[r]] += t_val[r] * y;
        }
      for (int q = c_outer[d]; q < c_outer[d + 1]; ++q) {
        c_val[q] = ac[c_inner[q]];
        ac[c_inner[q]] = 0.0;
      }
    }
  }
  return Ac_;
}

namespace {

// CHOLMOD and its BLAS on the calling thread alone while this is in scope; the ICVs changed are
// the calling thread's own (libgomp keeps both per thread: checked with GCC 12's), restored on
// exit, so neither Blender's threads nor the solver's own loops are touched.
// - BLAS: measured here, OpenBLAS's OpenMP threads on CHOLMOD's many small supernodes made
//   factorizations 1.7x (5k tets) to 3x (100k) slower on a quiet machine, and far worse on a
//   busy one. The OpenMP build of OpenBLAS sizes each call by omp_get_max_threads().
// - CHOLMOD 3 (SuiteSparse 5) forks a team of CHOLMOD_OMP_NUM_THREADS = 4 (a num_threads clause,
//   compiled in, deaf to omp_set_num_threads) in its loops over each large supernode
//   (cholmod_super_numeric): with no active level allowed, those regions run on this thread.
//   That team made the 3000-tet morph benchmark twice as slow on 1 and on 2 threads (issue 28),
//   and a team of 2 beside a 2-thread solver was still 1.2x slower than none.
class SerialCholmod {
 public:
  SerialCholmod() : threads_(omp_get_max_threads()), levels_(omp_get_max_active_levels()) {
    omp_set_num_threads(1);
    omp_set_max_active_levels(0);
  }
  ~SerialCholmod() {
    omp_set_max_active_levels(levels_);
    omp_set_num_threads(threads_);
  }

 private:
  int threads_, levels_;
};

class Cholesky : public LinearSolverBase, public Factorization {
 public:
#ifdef TETDEFORM_HAVE_CHOLMOD
  // An indefinite matrix is an expected outcome here (the exact Hessian is tried first, a shift
  // follows), and CHOLMOD prints "matrix not positive definite" on stdout at each one at any
  // print level above 0. info() reports every failure, so nothing is printed.
  Cholesky() { llt_.cholmod().print = 0; }
#endif
  using LinearSolverBase::solve;
  bool solve(const SparseMatrix& A, const Eigen::MatrixXd& B, Eigen::MatrixXd& X,
             bool definite_only) override {
    if (!factor(A, definite_only)) return false;
    const SerialCholmod serial;
    X = llt_.solve(B);
    return X.allFinite();
  }
  bool factor(const SparseMatrix& A, bool definite_only) override {
    const SerialCholmod serial;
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
      if (llt_.info() == Eigen::Success) return true;
      shift = shift == 0.0 ? 1e-10 * scale : shift * 10.0;
    }
    return false;
  }
  Eigen::MatrixXd solveFactored(const Eigen::MatrixXd& B) const override {
    const SerialCholmod serial;
    return llt_.solve(B);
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

// The coarse-grid part of the two-level preconditioner: P Ac^-1 P^T with Ac = P^T A P, factored
// by the same Cholesky as the direct solver (its symbolic analysis kept across Newton steps).
class CoarseCorrection {
 public:
  void setSpace(SparseMatrix P) { galerkin_ = GalerkinProduct(std::move(P)); }
  // True when a coarse space for A's unknowns is set.
  bool fits(const SparseMatrix& A) const {
    return galerkin_.P().cols() > 0 && galerkin_.P().rows() == A.rows();
  }
  // False when Ac does not factor even with a diagonal shift: then it is not used.
  bool compute(const SparseMatrix& A) {
    const SparseMatrix& Ac = galerkin_.compute(A);
    // A grid node that reaches its few free vertices with tiny trilinear weights makes Ac
    // numerically semi-definite (on a 256 x 128 UV sphere: diagonal 3.7e-10 against 0.48, and
    // every factorization failed, leaving block Jacobi alone at 90-350 CG iterations a solve
    // instead of 13-45). A shifted Ac is still a symmetric positive definite preconditioner.
    return factor_->factor(Ac, false);
  }
  // z += P Ac^-1 P^T r.
  void add(const Eigen::VectorXd& r, Eigen::VectorXd& z) const {
    z += galerkin_.P() * factor_->solveFactored(galerkin_.Pt() * r);
  }

 private:
  GalerkinProduct galerkin_;
  std::unique_ptr<Cholesky> factor_ = std::make_unique<Cholesky>();
};

// Preconditioned conjugate gradients on K u = b from u: K and the preconditioner M^-1 given as
// functions. Returns the iterations taken, or -1 at negative curvature with definite_only (else
// it stops there with the iterate so far).
template <class Apply, class Precondition>
int pcg(const Apply& K, const Precondition& M, const Eigen::VectorXd& b, Eigen::VectorXd& u,
        double tolerance, int max_it, bool definite_only) {
  Eigen::VectorXd r = b, z, p, Kp;
  if (!u.isZero(0.0)) {
    K(u, Kp);
    r -= Kp;
  }
  M(r, z);
  p = z;
  double rz = r.dot(z);
  const double stop = tolerance * b.norm();
  int it = 0;
  for (; it < max_it && r.norm() > stop; ++it) {
    K(p, Kp);
    const double curvature = p.dot(Kp);
    if (!(curvature > 0.0)) {  // negative curvature: keep the iterate so far, or give up
      if (definite_only) return -1;
      break;
    }
    const double alpha = rz / curvature;
    u += alpha * p;
    r -= alpha * Kp;
    M(r, z);
    const double rz_new = r.dot(z);
    p = z + (rz_new / rz) * p;
    rz = rz_new;
  }
  return it;
}

class ConjugateGradient : public LinearSolverBase {
 public:
  explicit ConjugateGradient(int max_it) : max_it_(max_it) {}
  void setCoarseSpace(SparseMatrix P) override { coarse_.setSpace(std::move(P)); }
  using LinearSolverBase::solve;
  bool solve(const SparseMatrix& A, const Eigen::MatrixXd& B, Eigen::MatrixXd& X,
             bool definite_only) override {
    const Preconditioner M = prepare(A);
    const bool blocks = hasBlockStructure(A);
    auto K = [&](const Eigen::VectorXd& u, Eigen::VectorXd& Ku) {
      symmetricProduct(A, u, Ku, blocks);
    };
    X.setZero(B.rows(), B.cols());
    int total = 0;
    for (Eigen::Index col = 0; col < B.cols(); ++col) {
      Eigen::VectorXd x = Eigen::VectorXd::Zero(B.rows());
      const int it = pcg(K, M, B.col(col), x, tolerance, max_it_, definite_only);
      if (it < 0) return false;
      X.col(col) = x;
      total += it;
      if (col == 0) lagCoarseGrid(it);
    }
    iterations = total;
    return X.allFinite();
  }
  // One CG on the whole bordered system, preconditioned by the two-level preconditioner of A
  // and D^-1 on the border: the Schur complement's n + 1 solves with A would each cost about
  // as many iterations as this one.
  bool solveBordered(const SparseMatrix& A, const Eigen::MatrixXd& C, const Eigen::MatrixXd& D,
                     const Eigen::VectorXd& b, const Eigen::VectorXd& c, Eigen::VectorXd& x,
                     Eigen::VectorXd& y, bool definite_only) override {
    const Preconditioner MA = prepare(A);
    const bool blocks = hasBlockStructure(A);
    const Eigen::Index m = A.rows(), n = D.rows();
    Eigen::LDLT<Eigen::MatrixXd> border(D);
    const bool border_ok = border.info() == Eigen::Success && (border.vectorD().array() > 0).all();
    const Eigen::VectorXd border_diagonal = D.diagonal().cwiseAbs().cwiseMax(1e-300);
    auto K = [&](const Eigen::VectorXd& u, Eigen::VectorXd& Ku) {
      Eigen::VectorXd Ax;
      symmetricProduct(A, u.head(m), Ax, blocks);
      Ku.resize(m + n);
      Ku.head(m) = Ax + C * u.tail(n);
      Ku.tail(n) = C.transpose() * u.head(m) + D * u.tail(n);
    };
    auto M = [&](const Eigen::VectorXd& r, Eigen::VectorXd& z) {
      Eigen::VectorXd za;
      MA(r.head(m), za);
      z.resize(m + n);
      z.head(m) = za;
      z.tail(n) = border_ok ? Eigen::VectorXd(border.solve(r.tail(n)))
                            : Eigen::VectorXd(r.tail(n).cwiseQuotient(border_diagonal));
    };
    Eigen::VectorXd rhs(m + n), u = Eigen::VectorXd::Zero(m + n);
    rhs << b, c;
    const int it = pcg(K, M, rhs, u, tolerance, max_it_, definite_only);
    if (it < 0) return false;
    iterations = it;
    lagCoarseGrid(it);
    x = u.head(m);
    y = u.tail(n);
    return u.allFinite();
  }
  bool needsFull() const override { return true; }
  std::string name() const override { return "cg"; }

 private:
  using Preconditioner = std::function<void(const Eigen::VectorXd&, Eigen::VectorXd&)>;

  // Block Jacobi of A, plus the coarse-grid correction when a coarse space is set.
  Preconditioner prepare(const SparseMatrix& A) {
    auto jacobi = std::make_shared<const BlockJacobi>(A);
    // The coarse operator is rebuilt only when CG has slowed down since its last rebuild: a
    // lagged one still preconditions well, and the Galerkin product costs several CG sweeps.
    if (coarse_.fits(A) && (!coarse_ok_ || last_iterations_ > 2 * fresh_iterations_)) {
      coarse_ok_ = coarse_.compute(A);
      fresh_iterations_ = -1;
    }
    const bool two_level = coarse_ok_ && coarse_.fits(A);
    return [this, jacobi, two_level](const Eigen::VectorXd& r, Eigen::VectorXd& z) {
      jacobi->apply(r, z);
      if (two_level) coarse_.add(r, z);
    };
  }
  // Records the iterations of a solve for prepare()'s rebuild test.
  void lagCoarseGrid(int iterations) {
    if (fresh_iterations_ < 0) fresh_iterations_ = std::max(iterations, 4);
    last_iterations_ = iterations;
  }

  int max_it_;
  CoarseCorrection coarse_;
  bool coarse_ok_ = false;
  int fresh_iterations_ = 0;  // CG iterations of the first solve after the last rebuild
  int last_iterations_ = 0;   // CG iterations of the last solve (its first column)
};

}  // namespace

bool LinearSolverBase::solveBordered(const SparseMatrix& A, const Eigen::MatrixXd& C,
                                     const Eigen::MatrixXd& D, const Eigen::VectorXd& b,
                                     const Eigen::VectorXd& c, Eigen::VectorXd& x,
                                     Eigen::VectorXd& y, bool definite_only) {
  const Eigen::Index n = D.rows();
  Eigen::MatrixXd R(b.size(), n + 1), Y;
  R.col(0) = b;
  R.rightCols(n) = C;
  if (!solve(A, R, Y, definite_only)) return false;
  Eigen::MatrixXd S = D - C.transpose() * Y.rightCols(n);
  S = 0.5 * (S + S.transpose()).eval();
  const Eigen::VectorXd rs = c - C.transpose() * Y.col(0);
  Eigen::LLT<Eigen::MatrixXd> llt(S);
  const double scale = std::max(S.diagonal().cwiseAbs().maxCoeff(), 1e-300);
  for (double shift = 1e-12 * scale; llt.info() != Eigen::Success; shift *= 10.0) {
    if (definite_only || shift > 1e6 * scale) return false;
    llt.compute(S + shift * Eigen::MatrixXd::Identity(n, n));
  }
  y = llt.solve(rs);
  x = Y.col(0) - Y.rightCols(n) * y;
  return x.allFinite() && y.allFinite();
}

// Free vertices per coarse node: 64 (four times coarser per axis) measured fastest on the bar
// benchmark, against 27 and 125.
constexpr double kCoarsening = 64.0;

SparseMatrix gridCoarseSpace(const Points& X, const std::vector<char>& fixed) {
  const int nv = static_cast<int>(X.rows());
  int nfree = 0;
  for (char f : fixed) nfree += !f;
  const Vec3 lo = X.colwise().minCoeff(), hi = X.colwise().maxCoeff();
  const Vec3 size = (hi - lo).cwiseMax(1e-12 * (hi - lo).maxCoeff());
  // Cells of side h so that the grid has about nfree / kCoarsening nodes.
  const double h = std::cbrt(size.prod() * kCoarsening / std::max(nfree, 1));
  Eigen::Array3i cells;
  for (int k = 0; k < 3; ++k) cells(k) = std::max(1, static_cast<int>(std::ceil(size(k) / h)));
  auto node = [&](int i, int j, int k) { return i + (cells(0) + 1) * (j + (cells(1) + 1) * k); };
  std::vector<Eigen::Triplet<double>> w;
  std::vector<int> column(static_cast<size_t>(cells(0) + 1) * (cells(1) + 1) * (cells(2) + 1), -1);
  int ncols = 0;
  for (int v = 0; v < nv; ++v) {
    if (fixed[v]) continue;
    Eigen::Array3i c;
    Vec3 t;
    for (int k = 0; k < 3; ++k) {
      const double u = (X(v, k) - lo(k)) / size(k) * cells(k);
      c(k) = std::clamp(static_cast<int>(std::floor(u)), 0, cells(k) - 1);
      t(k) = u - c(k);
    }
    for (int corner = 0; corner < 8; ++corner) {
      const int dx = corner & 1, dy = (corner >> 1) & 1, dz = corner >> 2;
      const double weight =
          (dx ? t(0) : 1 - t(0)) * (dy ? t(1) : 1 - t(1)) * (dz ? t(2) : 1 - t(2));
      if (weight == 0.0) continue;
      int& col = column[node(c(0) + dx, c(1) + dy, c(2) + dz)];
      if (col < 0) col = ncols++;
      for (int k = 0; k < 3; ++k) w.emplace_back(3 * v + k, 3 * col + k, weight);
    }
  }
  SparseMatrix P(3 * nv, 3 * ncols);
  P.setFromTriplets(w.begin(), w.end());
  return P;
}

std::unique_ptr<LinearSolverBase> makeCholesky() { return std::make_unique<Cholesky>(); }

std::unique_ptr<Factorization> makeFactorization() { return std::make_unique<Cholesky>(); }

std::unique_ptr<LinearSolverBase> makeConjugateGradient(int max_iterations) {
  return std::make_unique<ConjugateGradient>(max_iterations);
}

}  // namespace tetdeform
