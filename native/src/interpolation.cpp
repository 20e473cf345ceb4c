#include "tetdeform/interpolation.h"

#include <Eigen/SVD>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <optional>
#include <stdexcept>

#include "tetdeform/constraints.h"
#include "tetdeform/flip_bound.h"
#include "tetdeform/solver.h"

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

// The solve of one blend (interpolate()): unanchored, aligned rigidly onto the states.
SolveResult solveBlend(const TetMesh& mesh, std::vector<Term> terms,
                       const std::vector<Points>& states, const std::vector<double>& weights,
                       const std::vector<int>& anchors, const Points& start,
                       const InterpolationOptions& opt) {
  const Objective objective(mesh, std::move(terms), opt.metric, opt.volume_stiffness);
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
  if (anchors.empty() && r.status != Status::InvalidInput)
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

// |det| of the 3x3 system by which the pins' b and c coordinates hold the rotations about a, over
// |b - a|^2 |c - a| (rigidPins' layout: a three pins, b two, c one).
double pinDeterminant(const Points& X, const std::vector<CoordinatePin>& pins) {
  const Vec3 xa = X.row(pins[0].vertex).transpose();
  const Vec3 rb = X.row(pins[3].vertex).transpose() - xa, rc = X.row(pins[5].vertex).transpose() - xa;
  Mat3 R;
  R.row(0) = rb.cross(Vec3::Unit(pins[3].axis)).transpose();
  R.row(1) = rb.cross(Vec3::Unit(pins[4].axis)).transpose();
  R.row(2) = rc.cross(Vec3::Unit(pins[5].axis)).transpose();
  return std::abs(R.determinant()) / std::max(rb.squaredNorm() * rc.norm(), 1e-300);
}

}  // namespace

double pinConditioning(const Points& X, const std::vector<CoordinatePin>& pins) {
  if (pins.size() != 6) return 0.0;
  return pinDeterminant(X, pins) / std::max(pinDeterminant(X, rigidPins(X)), 1e-300);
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
  return solveBlend(mesh, std::move(terms), states, weights, anchors, start, options);
}

bool CrossfadeError::within(double tolerance) const {
  return inverted == 0 && tet <= tolerance && volume <= tolerance;
}

CrossfadeError crossfadeError(const TetMesh& mesh, const Points& C, const Points& X) {
  CrossfadeError e;
  double vc = 0.0, vx = 0.0;
  for (int t = 0; t < mesh.numTets(); ++t) {
    const double c = edgeMatrix(C, mesh.tets(), t).determinant();
    const double x = edgeMatrix(X, mesh.tets(), t).determinant();
    // Flat relative to the solved tet (rounding is not a volume).
    if (!(c > 1e-12 * x)) ++e.inverted;
    e.tet = std::max(e.tet, std::abs(c - x) / x);
    vc += c;
    vx += x;
  }
  e.volume = std::abs(vc - vx) / vx;
  return e;
}

namespace {

// One sample of a morph: its value s, positions and the solve that made them.
struct Sample {
  double s;
  Points X;
  SolveResult result;
};

// The chain morph's work: continuation through each segment (placed by least rigid motion and
// closed onto the segment's end state), then the crossfade refinement of the gaps.
class Morph {
 public:
  Morph(const TetMesh& mesh, const std::vector<Points>& states, const std::vector<int>& anchors,
        const InterpolationOptions& opt, const std::function<bool(int, int)>& progress)
      : mesh_(mesh), states_(states), anchors_(anchors), opt_(opt), progress_(progress),
        weights_(vertexVolumes(mesh)) {
    for (size_t k = 0; k < states.size(); ++k) per_state_.push_back(stateTerms(mesh, states[k], k));
    segments_.resize(states.size() - 1);
  }

  // Solves the requested samples (sorted, checked) and refines; fills out.
  void run(const std::vector<double>& samples, MorphResult& out) {
    std::vector<double> wanted = samples;
    if (opt_.crossfade_tolerance > 0.0)  // gaps then never span a state
      for (double k = std::ceil(samples.front()); k <= samples.back(); k += 1.0) wanted.push_back(k);
    std::sort(wanted.begin(), wanted.end());
    wanted.erase(std::unique(wanted.begin(), wanted.end()), wanted.end());
    estimate_ = static_cast<int>(wanted.size());
    for (size_t i = 0; i < wanted.size() && ok();) {
      const int segment = segmentOf(wanted[i]);
      size_t j = i;
      while (j < wanted.size() && segmentOf(wanted[j]) == segment && !isState(wanted[j])) ++j;
      if (j == i) {  // a state itself, exactly
        const int k = static_cast<int>(wanted[i]);
        SolveResult r;
        r.positions = states_[k];
        r.status = Status::Converged;
        r.reach_iterations = 1;
        out_.push_back({wanted[i], states_[k], std::move(r)});
        ++i;
        advance();
        continue;
      }
      continueSegment(segment, std::vector<double>(wanted.begin() + i, wanted.begin() + j));
      i = j;
    }
    if (ok() && opt_.crossfade_tolerance > 0.0) refine(out);
    for (Sample& sample : out_) {
      out.values.push_back(sample.s);
      out.positions.push_back(std::move(sample.X));
      sample.result.positions.resize(0, 3);  // before placement: positions has the samples
      out.samples.push_back(std::move(sample.result));
    }
    out.status = status_;
    out.message = message_;
  }

 private:
  int segmentOf(double s) const {
    return std::min(static_cast<int>(std::floor(s)), static_cast<int>(states_.size()) - 2);
  }
  static bool isState(double s) { return s == std::floor(s); }
  bool ok() const { return status_ == Status::Converged; }

  // A segment's solver: one Session over the terms of both its states, kept across its blends
  // (the Hessian pattern, colouring, symbolic factorization or coarse space are built once).
  struct Segment {
    std::vector<Term> terms;  // state i's terms, then state i + 1's, each state at weight 1
    std::vector<CoordinatePin> pins;
    std::unique_ptr<Session> session;
    double t = 0.0;  // the blend the session is at
  };

  // The term weights of segment i's blend at t: (1 - t) and t on each state's terms.
  std::vector<double> termWeights(int i, double t) {
    const std::vector<Term>& terms = segment(i).terms;
    std::vector<double> w(terms.size());
    const size_t half = terms.size() / 2;
    for (size_t k = 0; k < terms.size(); ++k) w[k] = (k < half ? 1.0 - t : t) * terms[k].weight;
    return w;
  }

  Segment& segment(int i) {
    Segment& s = segments_[i];
    if (s.terms.empty()) {
      s.terms = per_state_[i];
      s.terms.insert(s.terms.end(), per_state_[i + 1].begin(), per_state_[i + 1].end());
    }
    return s;
  }

  // Segment i's blend at t as an Objective.
  Objective blendObjective(int i, double t) {
    std::vector<Term> terms = segment(i).terms;
    const std::vector<double> w = termWeights(i, t);
    for (size_t k = 0; k < terms.size(); ++k) terms[k].weight = w[k];
    return Objective(mesh_, std::move(terms), opt_.metric, opt_.volume_stiffness);
  }

  // The energy of segment i's blend at t at X (#V by 3).
  double blendEnergy(int i, double t, const Points& X) { return blendObjective(i, t).energy(X); }

  // Anchors at the blend of their positions at t, or the rigid pins.
  Constraints constraints(int i, double t, const std::vector<CoordinatePin>& pins) const {
    Constraints c;
    if (anchors_.empty()) {
      c.addCoordinatePins(pins);
    } else {
      Points targets(anchors_.size(), 3);
      for (size_t k = 0; k < anchors_.size(); ++k)
        targets.row(k) = (1.0 - t) * states_[i].row(anchors_[k]) + t * states_[i + 1].row(anchors_[k]);
      c.addHandle(anchors_, targets);
    }
    return c;
  }

  // Puts segment i's session at the blend t and the start (#V by 3, flip-free). A new session
  // is bound when the pins of the last would be ill conditioned there: they hold coordinates,
  // and a part that turns far can make them stop holding a rotation.
  void place(int i, double t, const Points& start) {
    Segment& s = segment(i);
    if (!s.session || (anchors_.empty() && pinConditioning(start, s.pins) < 0.5)) {
      s.pins = anchors_.empty() ? rigidPins(start) : std::vector<CoordinatePin>{};
      s.session = std::make_unique<Session>(blendObjective(i, t), constraints(i, t, s.pins),
                                            start, opt_.solver);
    } else {
      s.session->setTermWeights(termWeights(i, t));
      if (!anchors_.empty()) s.session->setConstraints(constraints(i, t, s.pins));
      s.session->setPositions(start);
    }
    s.t = t;
  }

  // The blend of segment i at t solved from start (predicted: along the tangent); unanchored,
  // placed by its best rigid fit onto `onto`.
  SolveResult solveFrom(int i, double t, const Points& start, const Points& onto, bool predicted) {
    SolveResult r;
    try {
      place(i, t, start);
    } catch (const std::invalid_argument& e) {
      r.positions = start;
      r.message = e.what();
      return r;  // InvalidInput
    }
    Session& session = *segments_[i].session;
    session.setDecrementTolerance(predicted && opt_.predictor ? opt_.predicted_decrement
                                                              : opt_.solver.decrement_tolerance);
    r = session.run();
    if (usable(r) && anchors_.empty())
      r.positions = transformed(r.positions, rigidFit(r.positions, onto, weights_));
    return r;
  }

  // The start for segment i's blend at t from its session's solution X at s.t, with tangent v
  // there (Session::tangent): the quadratic through another solution (`before`, at before_t,
  // the one before or, for a gap's middle, the one after) with X and v there, or without it
  // the Euler step X + (t - s.t) v; cut at the flip bound.
  Points predict(int i, double t, const Points* before, double before_t) {
    Segment& s = segments_[i];
    const Points& X = s.session->positions();
    if (!opt_.predictor) return X;
    std::vector<double> rate = termWeights(i, 1.0);
    for (size_t k = 0; k < rate.size() / 2; ++k) rate[k] = -s.terms[k].weight;
    Points target_rate(anchors_.size(), 3);
    for (size_t k = 0; k < anchors_.size(); ++k)
      target_rate.row(k) = states_[i + 1].row(anchors_[k]) - states_[i].row(anchors_[k]);
    const double h = t - s.t;
    Points D;
    try {
      D = h * s.session->tangent(rate, target_rate);
    } catch (const std::runtime_error&) {  // the linear solve failed: no prediction
      return X;
    }
    if (before) {  // X(s.t - g) = X - g v + g^2 c gives the curvature c
      const double g = s.t - before_t;
      D += (h * h / (g * g)) * (*before - X + (g / h) * D);
    }
    const double safety = opt_.solver.flip_safety;
    return X + std::min(1.0, safety * flipBound(X, D, mesh_.tets(), 1.0 / safety)) * D;
  }

  // False (and the status set) when the solve failed or the user cancelled.
  bool accept(const SolveResult& r, double s) {
    if (!usable(r)) {
      status_ = r.status == Status::Cancelled ? Status::Cancelled : Status::Unreachable;
      message_ = "sample s = " + std::to_string(s) + " was not reached flip-free: " +
                 statusName(r.status) + (r.message.empty() ? "" : ", " + r.message);
      return false;
    }
    return advance();
  }

  // Reports one more sample or solve done; false (and the status set) when cancelled.
  bool advance() {
    ++done_;
    estimate_ = std::max(estimate_, done_ + 1);
    if ((progress_ && !progress_(done_, estimate_)) ||
        (opt_.solver.cancel && opt_.solver.cancel->load())) {
      status_ = Status::Cancelled;
      message_ = "cancelled after " + std::to_string(done_) + " samples and checks";
      return false;
    }
    return true;
  }

  // The in-betweens s_values (ascending, inside segment) by continuation from its start state,
  // each predicted from the one before along the tangent.
  void continueSegment(int segment, const std::vector<double>& s_values) {
    const size_t first = out_.size();
    try {  // the start state is the blend's minimiser at t = 0: nothing to solve
      place(segment, 0.0, states_[segment]);
    } catch (const std::invalid_argument& e) {
      status_ = Status::InvalidInput;
      message_ = e.what();
      return;
    }
    const Points* before = &states_[segment];  // the last sample, placed
    Points previous;  // the solution before the session's, in its placement, and its t
    double previous_t = -1.0;
    auto next = [&](double t) {
      Points start = predict(segment, t, previous_t >= 0.0 ? &previous : nullptr, previous_t);
      // A long step can predict into another basin: then start from the solution itself.
      const Points& X = segments_[segment].session->positions();
      if (!(blendEnergy(segment, t, start) < blendEnergy(segment, t, X))) start = X;
      previous = X;
      previous_t = segments_[segment].t;
      return start;
    };
    for (double s : s_values) {
      SolveResult r = solveFrom(segment, s - segment, next(s - segment), *before, true);
      if (!accept(r, s)) {
        if (usable(r)) out_.push_back({s, r.positions, std::move(r)});
        return;  // the samples before stay in the segment start's placement
      }
      Points X = r.positions;
      out_.push_back({s, std::move(X), std::move(r)});
      before = &out_.back().X;
    }
    if (!anchors_.empty()) return;
    // The segment's end, placed the same way, and the rigid motion G from it onto the end state:
    // each sample takes its share t of G (slerp about the end's centroid).
    const Points placed_last = *before;
    const SolveResult end = solveFrom(segment, 1.0, next(1.0), placed_last, true);
    if (!usable(end)) {
      accept(end, segment + 1.0);
      return;
    }
    const Mat4 G = rigidFit(end.positions, states_[segment + 1], weights_);
    const Vec3 c = centroid(end.positions, weights_);
    for (size_t j = first; j < out_.size(); ++j)
      out_[j].X = transformed(out_[j].X,
                              interpolateTransform(Mat4::Identity(), G, out_[j].s - segment, c));
    out_.back().result.total_seconds += end.total_seconds;
  }

  // A gap between neighbouring samples a and b (indices into out_) with its middle solved.
  struct Gap {
    double score;  // worst figure over the tolerance (> 1: misses); inverted tets: +inf
    double width;  // b's sample value less a's
    int a;
    Sample middle;
    CrossfadeError error;
  };

  // Solves the middle of the gap (a, a + 1) and measures its crossfade there.
  std::optional<Gap> measure(int a) {
    const Sample &A = out_[a], &B = out_[a + 1];
    const double s = 0.5 * (A.s + B.s);
    const int segment = segmentOf(A.s);
    const double t = s - segment;
    const Points C = 0.5 * (A.X + B.X);
    // The crossfade is the nearer start (the middle of the chord) unless it inverts a tet or
    // lies higher than the sample (a chord across a far turn collapses the shape).
    Points start = crossfadeError(mesh_, C, A.X).inverted == 0 &&
                           blendEnergy(segment, t, C) < blendEnergy(segment, t, A.X)
                       ? C
                       : A.X;
    // Better: the quadratic from A along its tangent through B, (3 A + B) / 4 + (t_b - t_a) v / 4.
    bool predicted = false;
    if (opt_.predictor) {
      try {
        place(segment, A.s - segment, A.X);
        Points guess = predict(segment, t, &B.X, B.s - segment);
        if (blendEnergy(segment, t, guess) < blendEnergy(segment, t, start)) {
          start = std::move(guess);
          predicted = true;
        }
      } catch (const std::invalid_argument&) {  // A cannot start a session: no prediction
      }
    }
    SolveResult r = solveFrom(segment, t, start, C, predicted);
    ++checks_;
    if (!accept(r, s)) return std::nullopt;
    const CrossfadeError error = crossfadeError(mesh_, C, r.positions);
    Gap g{0.0, B.s - A.s, a, {s, r.positions, std::move(r)}, error};
    const double tol = opt_.crossfade_tolerance;
    g.score = g.error.inverted ? std::numeric_limits<double>::infinity()
                               : std::max(g.error.tet, g.error.volume) / tol;
    return g;
  }

  // Inserts the middles of failing gaps, worst first, until every gap is within the tolerance
  // or max_samples is reached; the figures are those of the final gaps.
  void refine(MorphResult& out) {
    std::vector<Gap> gaps;
    for (int a = 0; a + 1 < static_cast<int>(out_.size()); ++a) {
      estimate_ = std::max(estimate_, done_ + static_cast<int>(out_.size()) - a);
      std::optional<Gap> g = measure(a);
      if (!g) return;
      gaps.push_back(std::move(*g));
    }
    // A gap this narrow that still misses is not a chord to shorten: the path of minimisers
    // jumps there (another branch), and halving it again would only pile up samples.
    constexpr double kNarrowest = 1.0 / 4096.0;
    auto splittable = [&](const Gap& g) { return g.score > 1.0 && g.width > kNarrowest; };
    while (static_cast<int>(out_.size()) < opt_.max_samples) {
      auto worst = gaps.end();
      for (auto g = gaps.begin(); g != gaps.end(); ++g)
        if (splittable(*g) && (worst == gaps.end() || g->score > worst->score)) worst = g;
      if (worst == gaps.end()) break;
      // Insert the middle after sample a; indices past it shift by one.
      const int a = worst->a;
      out_.insert(out_.begin() + a + 1, std::move(worst->middle));
      gaps.erase(worst);
      for (Gap& g : gaps)
        if (g.a > a) ++g.a;
      for (int side : {a, a + 1}) {
        std::optional<Gap> g = measure(side);
        if (!g) return;
        gaps.push_back(std::move(*g));
      }
    }
    for (const Gap& g : gaps) {
      if (g.score > 1.0) out.crossfade_met = false;
      out.crossfade.tet = std::max(out.crossfade.tet, g.error.tet);
      out.crossfade.volume = std::max(out.crossfade.volume, g.error.volume);
      out.crossfade.inverted = std::max(out.crossfade.inverted, g.error.inverted);
    }
    out.checks = checks_;
  }

  const TetMesh& mesh_;
  const std::vector<Points>& states_;
  const std::vector<int>& anchors_;
  const InterpolationOptions& opt_;
  const std::function<bool(int, int)>& progress_;
  const std::vector<double> weights_;  // vertex volumes: the rigid fits' weights
  std::vector<std::vector<Term>> per_state_;
  std::vector<Segment> segments_;
  std::vector<Sample> out_;
  Status status_ = Status::Converged;
  std::string message_;
  int done_ = 0, estimate_ = 0, checks_ = 0;
};

}  // namespace

MorphResult morphSequence(const TetMesh& mesh, const std::vector<Points>& states,
                          const std::vector<double>& samples, const std::vector<int>& anchors,
                          const InterpolationOptions& opt,
                          const std::function<bool(int, int)>& progress) {
  const auto t0 = std::chrono::steady_clock::now();
  const int K = static_cast<int>(states.size());
  if (K < 2) throw std::invalid_argument("a morph needs at least two states");
  if (samples.empty()) throw std::invalid_argument("a morph needs at least one sample");
  for (size_t i = 0; i < samples.size(); ++i) {
    if (!(samples[i] >= 0.0 && samples[i] <= K - 1))
      throw std::invalid_argument("sample " + std::to_string(i) + " (" +
                                  std::to_string(samples[i]) + ") is outside [0, " +
                                  std::to_string(K - 1) + "]");
    if (i > 0 && !(samples[i] > samples[i - 1]))
      throw std::invalid_argument("samples must be strictly increasing (sample " +
                                  std::to_string(i) + ")");
  }
  if (!(opt.crossfade_tolerance >= 0.0) || !std::isfinite(opt.crossfade_tolerance))
    throw std::invalid_argument("the crossfade tolerance must be finite and >= 0");
  if (opt.crossfade_tolerance > 0.0 && opt.max_samples < 2)
    throw std::invalid_argument("max_samples must be at least 2 to refine a morph");
  checkAnchors(anchors, states[0]);
  MorphResult out;
  Morph(mesh, states, anchors, opt, progress).run(samples, out);
  out.total_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

}  // namespace tetdeform
