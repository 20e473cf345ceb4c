#include "tetdeform/interpolation.h"

#include <Eigen/SVD>
#include <chrono>
#include <cmath>
#include <stdexcept>

#include "tetdeform/constraints.h"
#include "tetdeform/flip_bound.h"

namespace tetdeform {

namespace {

// One state's terms at weight 1: B = A(state)^-1, w = |e| / sum |e|.
std::vector<Term> stateTerms(const TetMesh& mesh, const Points& state, size_t k) {
  if (state.rows() != mesh.numVertices())
    throw std::invalid_argument("state " + std::to_string(k) + " has " +
                                std::to_string(state.rows()) + " vertices, the mesh " +
                                std::to_string(mesh.numVertices()));
  if (!state.allFinite())
    throw std::invalid_argument("state " + std::to_string(k) + " has non-finite positions");
  std::vector<Term> terms(mesh.numTets());
  double total = 0.0;
  for (int t = 0; t < mesh.numTets(); ++t) {
    const Mat3 A = edgeMatrix(state, mesh.tets(), t);
    const double det = A.determinant();
    if (!(det > 0.0))
      throw std::invalid_argument("state " + std::to_string(k) + " is not flip-free: tet " +
                                  std::to_string(t) + " is inverted or flat");
    terms[t] = Term{t, A.inverse(), det / 6.0};
    total += det / 6.0;
  }
  for (Term& term : terms) term.weight /= total;
  return terms;
}

// The blend of per-state terms (each at weight 1) with weights w (checked, normalised here).
std::vector<Term> blendTerms(const std::vector<std::vector<Term>>& per_state,
                             const std::vector<double>& w) {
  if (w.size() != per_state.size())
    throw std::invalid_argument(std::to_string(per_state.size()) + " states but " +
                                std::to_string(w.size()) + " weights");
  double sum = 0.0;
  for (double x : w) {
    if (!(x >= 0.0) || !std::isfinite(x))
      throw std::invalid_argument("blend weights must be finite and >= 0");
    sum += x;
  }
  if (!(sum > 0.0)) throw std::invalid_argument("blend weights sum to zero");
  std::vector<Term> terms;
  for (size_t k = 0; k < w.size(); ++k) {
    if (w[k] == 0.0) continue;
    for (Term term : per_state[k]) {
      term.weight *= w[k] / sum;
      terms.push_back(term);
    }
  }
  return terms;
}

void checkAnchors(const std::vector<int>& anchors, const Points& blend) {
  if (anchors.empty()) return;
  Points P(anchors.size(), 3);
  for (size_t i = 0; i < anchors.size(); ++i) {
    if (anchors[i] < 0 || anchors[i] >= blend.rows())
      throw std::invalid_argument("anchor vertex " + std::to_string(anchors[i]) + " out of range");
    P.row(i) = blend.row(anchors[i]);
  }
  const Eigen::MatrixXd centred = P.rowwise() - P.colwise().mean();
  // min(#anchors, 3) singular values: fewer than three anchors cannot hold a rotation at all.
  const Eigen::VectorXd s = Eigen::JacobiSVD<Eigen::MatrixXd>(centred).singularValues();
  if (anchors.size() < 3 || !(s(1) > 1e-9 * std::max(s(0), 1e-300)))
    throw std::invalid_argument(
        "the anchors must hold at least three non-collinear vertices to fix the rigid motion "
        "(or give none: the blend is then aligned rigidly)");
}

// The solve of one blend; the shared core of interpolate() and morphSequence().
SolveResult solveBlend(const TetMesh& mesh, std::vector<Term> terms,
                       const std::vector<Points>& states, const std::vector<double>& weights,
                       const std::vector<int>& anchors, const Points& start,
                       const InterpolationOptions& opt, bool align) {
  const Objective objective(mesh, std::move(terms), opt.metric);
  Constraints c;
  if (anchors.empty()) {
    c.addCoordinatePins(rigidPins(start));
  } else {
    const Points blend = blendPositions(states, weights);
    Points targets(anchors.size(), 3);
    for (size_t i = 0; i < anchors.size(); ++i) targets.row(i) = blend.row(anchors[i]);
    c.addHandle(anchors, targets);
  }
  SolveResult r = solve(objective, c, start, opt.solver);
  if (align && anchors.empty() && r.status != Status::InvalidInput)
    alignRigidly(r.positions, states, weights, vertexVolumes(mesh));
  return r;
}

bool usable(const SolveResult& r) {
  return (r.status == Status::Converged || r.status == Status::IterationLimit ||
          r.status == Status::TimeLimit) &&
         r.reach_iterations > 0;
}

}  // namespace

std::vector<Term> interpolationTerms(const TetMesh& mesh, const std::vector<Points>& states,
                                     const std::vector<double>& weights) {
  std::vector<std::vector<Term>> per_state;
  for (size_t k = 0; k < states.size(); ++k)
    per_state.push_back(stateTerms(mesh, states[k], k));
  return blendTerms(per_state, weights);
}

Points blendPositions(const std::vector<Points>& states, const std::vector<double>& weights) {
  Points B = Points::Zero(states.at(0).rows(), 3);
  double sum = 0.0;
  for (size_t k = 0; k < states.size(); ++k) {
    B += weights.at(k) * states[k];
    sum += weights[k];
  }
  return B / sum;
}

std::vector<CoordinatePin> rigidPins(const Points& X) {
  const Vec3 centre = X.colwise().mean().transpose();
  int a = 0, b = 0, c = 0;
  (X.rowwise() - centre.transpose()).rowwise().squaredNorm().minCoeff(&a);
  (X.rowwise() - X.row(a)).rowwise().squaredNorm().maxCoeff(&b);
  const Vec3 xa = X.row(a).transpose(), axis = (X.row(b).transpose() - xa).normalized();
  double far = -1.0;
  for (int v = 0; v < X.rows(); ++v) {
    const double d = (X.row(v).transpose() - xa).cross(axis).squaredNorm();
    if (d > far) far = d, c = v;
  }
  // With a fixed, an infinitesimal rotation w moves x by w x (x - a); pinned coordinate i of x
  // reads w . ((x - a) x e_i). Two coordinates of b and one of c: the best-conditioned 3x3.
  const Vec3 rb = X.row(b).transpose() - xa, rc = X.row(c).transpose() - xa;
  double best = -1.0;
  int skip = 0, third = 0;
  for (int m = 0; m < 3; ++m)
    for (int k = 0; k < 3; ++k) {
      Mat3 R;
      R.row(0) = rb.cross(Vec3::Unit((m + 1) % 3)).transpose();
      R.row(1) = rb.cross(Vec3::Unit((m + 2) % 3)).transpose();
      R.row(2) = rc.cross(Vec3::Unit(k)).transpose();
      const double d = std::abs(R.determinant());
      if (d > best) best = d, skip = m, third = k;
    }
  return {{a, 0}, {a, 1}, {a, 2}, {b, (skip + 1) % 3}, {b, (skip + 2) % 3}, {c, third}};
}

namespace {

Vec3 centroid(const Points& Y, const std::vector<double>& w) {
  Vec3 c = Vec3::Zero();
  double W = 0.0;
  for (int v = 0; v < Y.rows(); ++v) c += w[v] * Y.row(v).transpose(), W += w[v];
  return c / W;
}

// The rotation R minimising sum_v w_v |R (x_v - cx) - (y_v - cy)|^2 (Kabsch).
Mat3 bestRotation(const Points& X, const Vec3& cx, const Points& Y, const Vec3& cy,
                  const std::vector<double>& w) {
  Mat3 H = Mat3::Zero();  // sum w (x - cx)(y - cy)^T
  for (int v = 0; v < X.rows(); ++v)
    H += w[v] * (X.row(v).transpose() - cx) * (Y.row(v).transpose() - cy).transpose();
  Eigen::JacobiSVD<Mat3> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat3 D = Mat3::Identity();
  D(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0 ? -1.0 : 1.0;
  return svd.matrixV() * D * svd.matrixU().transpose();
}

// X moved by the affine transform M (rows are points).
Points transformed(const Points& X, const Mat4& M) {
  return (X * M.topLeftCorner<3, 3>().transpose()).rowwise() +
         M.topRightCorner<3, 1>().transpose();
}

}  // namespace

void alignRigidly(Points& X, const std::vector<Points>& states, const std::vector<double>& weights,
                  const std::vector<double>& w) {
  const Vec3 cx = centroid(X, w);
  Vec3 target = Vec3::Zero();
  Eigen::Vector4d mean = Eigen::Vector4d::Zero(), reference = Eigen::Vector4d::Zero();
  double sum = 0.0, largest = -1.0;
  for (size_t k = 0; k < states.size(); ++k) {
    if (weights[k] <= 0.0) continue;
    const Vec3 ck = centroid(states[k], w);
    Eigen::Vector4d q = Eigen::Quaterniond(bestRotation(X, cx, states[k], ck, w)).coeffs();
    if (weights[k] > largest) largest = weights[k], reference = q;
    if (q.dot(reference) < 0.0) q = -q;  // the same rotation, on the reference's side
    mean += weights[k] * q;
    target += weights[k] * ck;
    sum += weights[k];
  }
  Mat4 M = Mat4::Identity();
  M.topLeftCorner<3, 3>() = Eigen::Quaterniond(mean.normalized()).toRotationMatrix();
  M.topRightCorner<3, 1>() = target / sum - M.topLeftCorner<3, 3>() * cx;
  X = transformed(X, M);
}

Mat4 rigidFit(const Points& X, const Points& reference, const std::vector<double>& w) {
  if (reference.rows() != X.rows() || static_cast<Eigen::Index>(w.size()) != X.rows())
    throw std::invalid_argument("rigidFit: X, reference and the weights differ in size");
  const Vec3 cx = centroid(X, w), cr = centroid(reference, w);
  Mat4 fit = Mat4::Identity();
  fit.topLeftCorner<3, 3>() = bestRotation(X, cx, reference, cr, w);
  fit.topRightCorner<3, 1>() = cr - fit.topLeftCorner<3, 3>() * cx;
  return fit;
}

std::vector<double> vertexVolumes(const TetMesh& mesh) {
  std::vector<double> w(mesh.numVertices(), 0.0);
  for (int t = 0; t < mesh.numTets(); ++t)
    for (int a = 0; a < 4; ++a) w[mesh.tets()(t, a)] += 0.25 * mesh.restVolume(t);
  return w;
}

SolveResult interpolate(const TetMesh& mesh, const std::vector<Points>& states,
                        const std::vector<double>& weights, const Points& start,
                        const std::vector<int>& anchors, const InterpolationOptions& options) {
  std::vector<Term> terms = interpolationTerms(mesh, states, weights);
  checkAnchors(anchors, blendPositions(states, weights));
  return solveBlend(mesh, std::move(terms), states, weights, anchors, start, options, true);
}

MorphResult morphSequence(const TetMesh& mesh, const std::vector<Points>& states,
                          const std::vector<double>& samples, const std::vector<int>& anchors,
                          const InterpolationOptions& opt,
                          const std::function<bool(int, int)>& progress) {
  const auto t0 = std::chrono::steady_clock::now();
  const int K = static_cast<int>(states.size());
  if (K < 2) throw std::invalid_argument("a morph needs at least two states");
  std::vector<std::vector<Term>> per_state;
  for (int k = 0; k < K; ++k) per_state.push_back(stateTerms(mesh, states[k], k));
  for (size_t i = 0; i < samples.size(); ++i) {
    if (!(samples[i] >= 0.0 && samples[i] <= K - 1))
      throw std::invalid_argument("sample " + std::to_string(i) + " (" +
                                  std::to_string(samples[i]) + ") is outside [0, " +
                                  std::to_string(K - 1) + "]");
    if (i > 0 && !(samples[i] > samples[i - 1]))
      throw std::invalid_argument("samples must be strictly increasing (sample " +
                                  std::to_string(i) + ")");
  }
  checkAnchors(anchors, states[0]);
  const std::vector<double> vertex_weights = vertexVolumes(mesh);
  auto weightsAt = [K](int segment, double t) {
    std::vector<double> w(K, 0.0);
    w[segment] = 1.0 - t;
    w[segment + 1] = t;
    return w;
  };

  MorphResult out;
  // The last two positions reached and their sample values: the continuation's history.
  std::vector<std::pair<double, Points>> history;
  auto remember = [&history](double s, const Points& X) {
    history.emplace_back(s, X);
    if (history.size() > 2) history.erase(history.begin());
  };
  auto solveAt = [&](int segment, double t, double s) {
    std::vector<double> w = weightsAt(segment, t);
    std::vector<Term> terms = blendTerms(per_state, w);
    const Points& X1 = history.back().second;
    Points start = X1;
    if (opt.predictor && history.size() == 2) {
      const auto& [s0, X0] = history.front();
      const Points D = (s - history.back().first) / (history.back().first - s0) * (X1 - X0);
      const double alpha =
          std::min(1.0, opt.solver.flip_safety *
                            flipBound(X1, D, mesh.tets(), 1.0 / opt.solver.flip_safety));
      const Points guess = X1 + alpha * D;
      const Objective objective(mesh, terms, opt.metric);
      if (objective.energy(guess) < objective.energy(X1)) start = guess;
    }
    return solveBlend(mesh, std::move(terms), states, w, anchors, start, opt, false);
  };
  // Unanchored samples of the open segment are solved in the gauge the pins carry along from
  // its start state; closing the segment solves its end (t = 1) in that gauge too, and moves
  // each sample by its share t of the rigid motion G that takes that end onto the end state
  // (slerp about the end's centroid): no pops, no drift, the state itself at t = 1.
  int open = -1;
  std::vector<std::pair<size_t, double>> pending;  // (index in out, t) of the open segment
  auto close = [&](bool solve_end) {
    if (open < 0 || pending.empty() || !anchors.empty() || !solve_end) {
      pending.clear();
      return;
    }
    const SolveResult end = solveAt(open, 1.0, open + 1.0);
    if (usable(end)) {
      const Vec3 c = centroid(end.positions, vertex_weights);
      const Vec3 c1 = centroid(states[open + 1], vertex_weights);
      Mat4 G = Mat4::Identity();
      G.topLeftCorner<3, 3>() = bestRotation(end.positions, c, states[open + 1], c1, vertex_weights);
      G.topRightCorner<3, 1>() = c1 - G.topLeftCorner<3, 3>() * c;
      for (const auto& [j, t] : pending)
        out.positions[j] = transformed(out.positions[j],
                                       interpolateTransform(Mat4::Identity(), G, t, c));
      out.samples.back().total_seconds += end.total_seconds;
      history = {{open + pending.back().second, out.positions[pending.back().first]}};
    }
    pending.clear();
  };

  const int n = static_cast<int>(samples.size());
  bool finished = true;
  for (int i = 0; i < n; ++i) {
    const double s = samples[i];
    const int segment = std::min(static_cast<int>(std::floor(s)), K - 2);
    const double t = s - segment;
    SolveResult r;
    if (t == 0.0 || t == 1.0) {  // a state itself, exactly
      const int k = segment + static_cast<int>(t);
      if (open == k - 1) close(true);
      r.positions = states[k];
      r.status = Status::Converged;
      r.reach_iterations = 1;
      remember(s, states[k]);
      open = k;
    } else {
      if (open != segment) {
        close(true);
        if (history.empty() || history.back().first != segment) remember(segment, states[segment]);
        open = segment;
      }
      r = solveAt(segment, t, s);
      if (usable(r)) {
        pending.emplace_back(out.positions.size(), t);
        remember(s, r.positions);
      }
    }
    if (!usable(r)) {
      out.status = r.status == Status::Cancelled ? Status::Cancelled : Status::Unreachable;
      out.message = "sample " + std::to_string(i) + " (s = " + std::to_string(s) +
                    ") was not reached flip-free: " + statusName(r.status) +
                    (r.message.empty() ? "" : ", " + r.message);
      finished = false;
      break;
    }
    out.positions.push_back(r.positions);
    out.samples.push_back(std::move(r));
    if ((progress && !progress(i + 1, n)) || (opt.solver.cancel && opt.solver.cancel->load())) {
      if (i + 1 < n) {
        out.status = Status::Cancelled;
        out.message = "cancelled after sample " + std::to_string(i);
        finished = false;
      }
      break;
    }
  }
  // A sequence cut short keeps its open segment in the gauge of the segment's start state.
  close(finished);
  out.total_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

}  // namespace tetdeform
