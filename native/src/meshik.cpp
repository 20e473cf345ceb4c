#include "tetdeform/meshik.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <numeric>
#include <queue>
#include <stdexcept>

#include "assembly.h"
#include "linear_solver.h"
#include "matrix3.h"
#include "parallel.h"
#include "tetdeform/transfer.h"

namespace tetdeform {

namespace {

using Clock = std::chrono::steady_clock;

double secondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

Mat3 skew(const Vec3& v) {
  Mat3 K;
  K << 0.0, -v(2), v(1), v(2), 0.0, -v(0), -v(1), v(0), 0.0;
  return K;
}

// exp([v]_x) and the left Jacobian J(v) of SO(3). Below t = 1e-2 the coefficients come from
// their series: (t - sin t) / t^3 loses all its digits to cancellation as t -> 0.
void expAndJacobian(const Vec3& v, Mat3& R, Mat3* J) {
  const double t2 = v.squaredNorm(), t = std::sqrt(t2);
  double a, b, c;  // sin t / t, (1 - cos t) / t^2, (t - sin t) / t^3
  if (t < 1e-2) {
    a = 1.0 - t2 / 6.0 + t2 * t2 / 120.0;
    b = 0.5 - t2 / 24.0 + t2 * t2 / 720.0;
    c = 1.0 / 6.0 - t2 / 120.0 + t2 * t2 / 5040.0;
  } else {
    a = std::sin(t) / t;
    b = (1.0 - std::cos(t)) / t2;
    c = (t - std::sin(t)) / (t2 * t);
  }
  const Mat3 K = skew(v), K2 = K * K;
  R = Mat3::Identity() + a * K + b * K2;
  if (J) *J = Mat3::Identity() + b * K + c * K2;
}

// Vertex-to-tet incidence in CSR form: the (tet, corner) pairs of vertex v at
// [start[v], start[v + 1]).
void buildIncidence(const Tets& T, int num_vertices, std::vector<int>& start,
                    std::vector<int>& tet, std::vector<int>& corner) {
  start.assign(num_vertices + 1, 0);
  for (Eigen::Index e = 0; e < T.rows(); ++e)
    for (int c = 0; c < 4; ++c) ++start[T(e, c) + 1];
  std::partial_sum(start.begin(), start.end(), start.begin());
  tet.resize(start.back());
  corner.resize(start.back());
  std::vector<int> next(start.begin(), start.end() - 1);
  for (Eigen::Index e = 0; e < T.rows(); ++e)
    for (int c = 0; c < 4; ++c) {
      const int k = next[T(e, c)]++;
      tet[k] = static_cast<int>(e);
      corner[k] = c;
    }
}

// The (up to) four tets sharing a face with each tet, -1 where the face is on the boundary: the
// other tet holding a face's three vertices is found among the tets of its first vertex
// (incidence start and tet from buildIncidence).
std::vector<std::array<int, 4>> faceNeighbours(const Tets& T, const std::vector<int>& start,
                                               const std::vector<int>& tet) {
  std::vector<std::array<int, 4>> nb(T.rows(), {{-1, -1, -1, -1}});
  auto holds = [&](int e, int v) { return (T.row(e).array() == v).any(); };
  for (Eigen::Index e = 0; e < T.rows(); ++e)
    for (int skip = 0; skip < 4; ++skip) {
      const int a = T(e, (skip + 1) % 4), b = T(e, (skip + 2) % 4), c = T(e, (skip + 3) % 4);
      for (int k = start[a]; k < start[a + 1]; ++k)
        if (tet[k] != e && holds(tet[k], b) && holds(tet[k], c)) {
          nb[e][skip] = tet[k];
          break;
        }
    }
  return nb;
}

// The branch of the log of a rotation (principal log p) closest to ref.
Vec3 closestBranch(const Vec3& p, const Vec3& ref) {
  const double angle = p.norm();
  // A rotation by ~0 has no axis of its own: its other branches lie along any axis, the
  // reference's is the one that can be close.
  Vec3 axis = angle > 1e-12 ? Vec3(p / angle) : Vec3::Zero();
  if (angle <= 1e-12 && ref.norm() > 0.0) axis = ref.normalized();
  Vec3 best = p;
  for (int k : {-1, 1}) {
    const Vec3 candidate = p + 2.0 * M_PI * k * axis;
    if ((candidate - ref).squaredNorm() < (best - ref).squaredNorm()) best = candidate;
  }
  return best;
}

// rotationLogs with the face neighbours given.
std::vector<Vec3> liftedLogs(const std::vector<Mat3>& R,
                             const std::vector<std::array<int, 4>>& nb) {
  const int nt = static_cast<int>(R.size());
  std::vector<Vec3> principal(nt), log(nt);
  for (int e = 0; e < nt; ++e) {
    const Eigen::AngleAxisd aa(R[e]);
    principal[e] = aa.angle() * aa.axis();
  }
  std::vector<int> order(nt);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    return principal[a].squaredNorm() < principal[b].squaredNorm();
  });
  std::vector<char> seen(nt, 0);
  std::queue<int> queue;
  for (int seed : order) {
    if (seen[seed]) continue;
    seen[seed] = 1;
    log[seed] = principal[seed];
    queue.push(seed);
    while (!queue.empty()) {
      const int e = queue.front();
      queue.pop();
      for (int n : nb[e])
        if (n >= 0 && !seen[n]) {
          seen[n] = 1;
          log[n] = closestBranch(principal[n], log[e]);
          queue.push(n);
        }
    }
  }
  return log;
}

std::string exampleLabel(size_t k) { return "MeshIK example " + std::to_string(k); }

}  // namespace

Mat3 expRotation(const Vec3& v) {
  Mat3 R;
  expAndJacobian(v, R, nullptr);
  return R;
}

Mat3 expRotationDerivative(const Vec3& v, const Vec3& dv) {
  Mat3 R, J;
  expAndJacobian(v, R, &J);
  return skew(J * dv) * R;
}

std::vector<Vec3> rotationLogs(const TetMesh& mesh, const std::vector<Mat3>& R) {
  if (static_cast<int>(R.size()) != mesh.numTets())
    throw std::invalid_argument("rotationLogs: " + std::to_string(R.size()) + " rotations for " +
                                std::to_string(mesh.numTets()) + " tets");
  std::vector<int> start, tet, corner;
  buildIncidence(mesh.tets(), mesh.numVertices(), start, tet, corner);
  return liftedLogs(R, faceNeighbours(mesh.tets(), start, tet));
}

MeshIK::MeshIK(const TetMesh& mesh, const std::vector<Points>& examples,
               const std::vector<int>& fixed, const MeshIKOptions& options)
    : rest_(mesh.rest()), tets_(mesh.tets()), options_(options), fixed_(fixed) {
  const auto start = Clock::now();
  const int nv = mesh.numVertices(), nt = mesh.numTets();
  num_weights_ = static_cast<int>(examples.size()) + (options.include_rest ? 1 : 0);
  if (num_weights_ < 1)
    throw std::invalid_argument("MeshIK needs at least one example (or the rest pose)");
  if (options.max_iterations < 1)
    throw std::invalid_argument("MeshIK: max_iterations must be >= 1");
  if (!(options.tolerance >= 0.0))
    throw std::invalid_argument("MeshIK: tolerance must be >= 0");
  if (!options.start_weights.empty() &&
      (static_cast<int>(options.start_weights.size()) != num_weights_ ||
       !std::all_of(options.start_weights.begin(), options.start_weights.end(),
                    [](double x) { return std::isfinite(x); })))
    throw std::invalid_argument("MeshIK: start_weights must be " + std::to_string(num_weights_) +
                                " finite values, one per weight");
  if (fixed.empty())
    throw std::invalid_argument(
        "MeshIK needs fixed vertices: without them the positions are free to translate");

  // Vertices no tet uses stay at rest: nothing determines them.
  std::vector<char> is_fixed(nv, 1);
  for (int e = 0; e < nt; ++e)
    for (int c = 0; c < 4; ++c) is_fixed[tets_(e, c)] = 0;
  std::vector<char> listed(nv, 0);
  for (int v : fixed) {
    if (v < 0 || v >= nv)
      throw std::invalid_argument("MeshIK: fixed vertex " + std::to_string(v) + " outside 0.." +
                                  std::to_string(nv - 1));
    if (listed[v])
      throw std::invalid_argument("MeshIK: fixed vertex " + std::to_string(v) +
                                  " is listed more than once");
    listed[v] = is_fixed[v] = 1;
  }

  // Every connected piece needs a fixed vertex, or its translation is free (the position block
  // would be singular): union-find over the tets' vertices.
  std::vector<int> parent(nv);
  std::iota(parent.begin(), parent.end(), 0);
  auto root = [&](int v) {
    while (parent[v] != v) v = parent[v] = parent[parent[v]];
    return v;
  };
  for (int e = 0; e < nt; ++e)
    for (int c = 1; c < 4; ++c) parent[root(tets_(e, c))] = root(tets_(e, 0));
  std::vector<char> anchored(nv, 0);
  for (int v : fixed) anchored[root(v)] = 1;
  for (int e = 0; e < nt; ++e)
    if (!anchored[root(tets_(e, 0))])
      throw std::invalid_argument("MeshIK: the connected piece holding tet " + std::to_string(e) +
                                  " has no fixed vertex, so its position is undetermined");

  free_index_.assign(nv, -1);
  for (int v = 0; v < nv; ++v)
    if (!is_fixed[v]) {
      free_index_[v] = static_cast<int>(free_vertices_.size());
      free_vertices_.push_back(v);
    }

  W_.resize(nt);
  a_.resize(nt);
  for (int e = 0; e < nt; ++e) {
    W_[e] = vertexMap(mesh.restInverse(e));
    a_[e] = mesh.restVolume(e) / mesh.totalRestVolume();
  }
  buildIncidence(tets_, nv, incidence_start_, incidence_tet_, incidence_corner_);

  // The features, per tet and weight. The rest pose is G = I: log R = 0, S = I.
  const int nw = num_weights_, first = options.include_rest ? 1 : 0;
  log_r_.assign(static_cast<size_t>(nw) * nt, Vec3::Zero());
  stretch_.assign(static_cast<size_t>(nw) * nt, Mat3::Identity());
  std::vector<std::array<int, 4>> neighbours;  // built for the first example that needs them
  for (size_t k = 0; k < examples.size(); ++k) {
    if (!examples[k].allFinite())
      throw std::invalid_argument(exampleLabel(k) + " has non-finite positions");
    std::vector<Mat3> G;
    try {
      G = deformationGradients(mesh, examples[k]);
    } catch (const std::invalid_argument& error) {
      throw std::invalid_argument(exampleLabel(k) + ": " + error.what());
    }
    const int i = first + static_cast<int>(k);
    if (options.linear) {
      for (int e = 0; e < nt; ++e) stretch_[static_cast<size_t>(nw) * e + i] = G[e];
      continue;
    }
    std::vector<Mat3> R(nt);
    for (int e = 0; e < nt; ++e) polar(G[e], R[e], stretch_[static_cast<size_t>(nw) * e + i]);
    if (neighbours.empty())
      neighbours = faceNeighbours(tets_, incidence_start_, incidence_tet_);
    const std::vector<Vec3> logs = liftedLogs(R, neighbours);
    for (int e = 0; e < nt; ++e) log_r_[static_cast<size_t>(nw) * e + i] = logs[e];
  }

  // The position block: per coordinate L_uv = sum_e a_e (W_e W_e^T)_{c(u) c(v)} over the free
  // vertices, the same for x, y and z, so one scalar matrix is factored (lower triangle).
  std::vector<Eigen::Triplet<double>> entries;
  entries.reserve(10 * static_cast<size_t>(nt));
  for (int e = 0; e < nt; ++e) {
    const Mat4 WWt = a_[e] * W_[e] * W_[e].transpose();
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j) {
        const int u = free_index_[tets_(e, i)], v = free_index_[tets_(e, j)];
        if (u >= 0 && v >= 0 && u >= v) entries.emplace_back(u, v, WWt(i, j));
      }
  }
  const int nf = static_cast<int>(free_vertices_.size());
  factor_ = makeFactorization();
  if (nf > 0) {
    SparseMatrix L(nf, nf);
    L.setFromTriplets(entries.begin(), entries.end());
    if (!factor_->factor(L, true))
      throw std::invalid_argument("MeshIK: the position block did not factor (degenerate tets?)");
  }
  setup_seconds_ = secondsSince(start);
}

MeshIK::~MeshIK() = default;

Mat3 MeshIK::feature(int e, const Eigen::VectorXd& w, Mat3* dT) const {
  const int nw = num_weights_;
  const Vec3* logs = log_r_.data() + static_cast<size_t>(nw) * e;
  const Mat3* S = stretch_.data() + static_cast<size_t>(nw) * e;
  Mat3 blend = Mat3::Zero();
  for (int i = 0; i < nw; ++i) blend += w(i) * S[i];
  if (options_.linear) {
    if (dT) std::copy(S, S + nw, dT);
    return blend;
  }
  Vec3 theta = Vec3::Zero();
  for (int i = 0; i < nw; ++i) theta += w(i) * logs[i];
  Mat3 R, J;
  expAndJacobian(theta, R, dT ? &J : nullptr);
  if (dT)
    for (int i = 0; i < nw; ++i) dT[i] = skew(J * logs[i]) * R * blend + R * S[i];
  return R * blend;
}

double MeshIK::residuals(const Points& Y, const Eigen::VectorXd& w, std::vector<Mat3>& r,
                         std::vector<Mat3>* Q) const {
  const int nt = static_cast<int>(tets_.rows()), nw = num_weights_;
  r.resize(nt);
  if (Q) Q->resize(static_cast<size_t>(nw) * nt);
  double E = 0.0;
#pragma omp parallel for schedule(static) reduction(+ : E) if (nt >= kParallelMinimum)
  for (int e = 0; e < nt; ++e) {
    Eigen::Matrix<double, 3, 4> Ye;
    for (int c = 0; c < 4; ++c) Ye.col(c) = Y.row(tets_(e, c)).transpose();
    r[e] = Ye * W_[e] - feature(e, w, Q ? Q->data() + static_cast<size_t>(nw) * e : nullptr);
    E += a_[e] * r[e].squaredNorm();
  }
  return E;
}

Eigen::MatrixXd MeshIK::scatter(const std::vector<Mat3>& M, int stride, int offset,
                                const std::vector<int>& vertices) const {
  const int n = static_cast<int>(vertices.size());
  Eigen::MatrixXd B(n, 3);
#pragma omp parallel for schedule(static) if (n >= kParallelMinimum)
  for (int f = 0; f < n; ++f) {
    const int v = vertices[f];
    Vec3 sum = Vec3::Zero();
    for (int k = incidence_start_[v]; k < incidence_start_[v + 1]; ++k) {
      const int e = incidence_tet_[k];
      sum += a_[e] * (M[static_cast<size_t>(stride) * e + offset] *
                      W_[e].row(incidence_corner_[k]).transpose());
    }
    B.row(f) = sum.transpose();
  }
  return B;
}

double MeshIK::energy(const Points& Y, const Eigen::VectorXd& w, Points* grad_y,
                      Eigen::VectorXd* grad_w) const {
  if (Y.rows() != rest_.rows() || w.size() != num_weights_)
    throw std::invalid_argument("MeshIK::energy: positions or weights of the wrong size");
  std::vector<Mat3> r, Q;
  const double E = residuals(Y, w, r, grad_w ? &Q : nullptr);
  if (grad_y) {
    std::vector<int> all(rest_.rows());
    std::iota(all.begin(), all.end(), 0);
    *grad_y = 2.0 * scatter(r, 1, 0, all);
  }
  if (grad_w) {
    grad_w->setZero(num_weights_);
    for (size_t e = 0; e < r.size(); ++e)
      for (int i = 0; i < num_weights_; ++i)
        (*grad_w)(i) -= 2.0 * a_[e] * (Q[num_weights_ * e + i].cwiseProduct(r[e])).sum();
  }
  return E;
}

MeshIKResult MeshIK::solve(const Points& fixed_positions) const {
  const auto start = Clock::now();
  MeshIKResult res;
  res.setup_seconds = setup_seconds_;
  if (fixed_positions.rows() != static_cast<Eigen::Index>(fixed_.size()) ||
      !fixed_positions.allFinite()) {
    res.positions = rest_;
    res.message = "MeshIK: fixed_positions must be " + std::to_string(fixed_.size()) +
                  " finite rows, one per fixed vertex";
    return res;
  }
  const int nt = static_cast<int>(tets_.rows()), nw = num_weights_;
  const int nf = static_cast<int>(free_vertices_.size());
  Points Y = rest_;
  for (size_t k = 0; k < fixed_.size(); ++k) Y.row(fixed_[k]) = fixed_positions.row(k);
  Eigen::VectorXd w = Eigen::VectorXd::Constant(nw, 1.0 / nw);
  if (!options_.start_weights.empty())
    w = Eigen::Map<const Eigen::VectorXd>(options_.start_weights.data(), nw);
  else if (options_.include_rest)
    w = Eigen::VectorXd::Unit(nw, 0);

  std::vector<Mat3> r, Q, r_try, Q_try;
  double E = residuals(Y, w, r, &Q);
  res.status = Status::IterationLimit;
  res.message = "iteration limit";
  for (int it = 0; it < options_.max_iterations; ++it) {
    // Gauss-Newton on the residuals r_e = Y_e W_e - T_e(w): the normal equations
    //   [L  -B(Q)] [dY]   [-B(r)   ]
    //   [.   QtQ ] [dw] = [ <Q, r> ]
    // with L the constant position block. dY = -Z_0 + sum_i dw_i Z_i for Z = L^-1 [B(r) B(Q_i)]
    // (one factorization, n + 1 back-solves of three columns each), and dw from the n x n Schur
    // complement QtQ - B(Q)^T Z.
    Eigen::MatrixXd rhs(nf, 3 * (nw + 1));
    rhs.leftCols(3) = scatter(r, 1, 0, free_vertices_);
    for (int i = 0; i < nw; ++i) rhs.middleCols(3 * (i + 1), 3) = scatter(Q, nw, i, free_vertices_);
    const Eigen::MatrixXd Z = nf > 0 ? factor_->solveFactored(rhs) : rhs;
    Eigen::MatrixXd schur = Eigen::MatrixXd::Zero(nw, nw);
    Eigen::VectorXd b = Eigen::VectorXd::Zero(nw);
    for (int e = 0; e < nt; ++e)
      for (int j = 0; j < nw; ++j) {
        const Mat3& Qj = Q[static_cast<size_t>(nw) * e + j];
        b(j) += a_[e] * Qj.cwiseProduct(r[e]).sum();
        for (int i = 0; i <= j; ++i)
          schur(j, i) += a_[e] * Qj.cwiseProduct(Q[static_cast<size_t>(nw) * e + i]).sum();
      }
    const Eigen::VectorXd gradient_w = -2.0 * b;  // dE/dw
    for (int j = 0; j < nw; ++j) {
      const auto BQj = rhs.middleCols(3 * (j + 1), 3);
      b(j) -= BQj.cwiseProduct(Z.leftCols(3)).sum();
      for (int i = 0; i <= j; ++i) schur(j, i) -= BQj.cwiseProduct(Z.middleCols(3 * (i + 1), 3)).sum();
    }
    // Examples that barely differ make the Schur complement nearly singular; a damping far
    // below its scale keeps the weights determined without moving the solution measurably.
    schur.diagonal().array() += 1e-12 * std::max(schur.diagonal().maxCoeff(), 1e-300);
    const Eigen::VectorXd dw = schur.ldlt().solve(b);
    Eigen::MatrixXd dY = -Z.leftCols(3);
    for (int i = 0; i < nw; ++i) dY += dw(i) * Z.middleCols(3 * (i + 1), 3);
    // Directional derivative of E along the step, for the Armijo condition.
    const double slope = 2.0 * rhs.leftCols(3).cwiseProduct(dY).sum() + gradient_w.dot(dw);

    auto moved = [&](double alpha) {
      Points Yt = Y;
      for (int f = 0; f < nf; ++f) Yt.row(free_vertices_[f]) += alpha * dY.row(f);
      return Yt;
    };
    double alpha = 1.0, E_try = 0.0;
    Points Y_try;
    bool accepted = false;
    for (int cut = 0;; ++cut, alpha *= 0.5) {
      Y_try = moved(alpha);
      E_try = residuals(Y_try, w + alpha * dw, r_try, &Q_try);
      // The linear feature space makes E quadratic: its Gauss-Newton step is the minimiser.
      accepted = options_.linear || E_try <= E + 1e-4 * alpha * slope;
      if (accepted || cut == 40) break;
    }
    if (!accepted) {
      res.status = Status::Converged;
      res.message = "converged: no descent along the Gauss-Newton step (stationary to rounding)";
      break;
    }
    Y = std::move(Y_try);
    w += alpha * dw;
    r.swap(r_try);
    Q.swap(Q_try);
    const double decrease = E - E_try;
    E = E_try;
    res.iterations = it + 1;
    res.energy_history.push_back(E);
    // E <= 1e-24 is a fit to 1e-12 in J, where rounding makes the last decreases noise.
    if (options_.linear || decrease <= options_.tolerance * E || E <= 1e-24) {
      res.status = Status::Converged;
      res.message = "converged";
      break;
    }
  }
  res.energy = E;
  res.weights.assign(w.data(), w.data() + nw);
  for (int e = 0; e < nt; ++e) {
    Eigen::Matrix<double, 3, 4> Ye;
    for (int c = 0; c < 4; ++c) Ye.col(c) = Y.row(tets_(e, c)).transpose();
    res.inverted += !((Ye * W_[e]).determinant() > 0.0);
  }
  res.positions = std::move(Y);
  res.seconds = secondsSince(start);
  return res;
}

MeshIKResult meshik(const TetMesh& mesh, const std::vector<Points>& examples,
                    const std::vector<int>& fixed, const Points& fixed_positions,
                    const MeshIKOptions& options) {
  return MeshIK(mesh, examples, fixed, options).solve(fixed_positions);
}

}  // namespace tetdeform
