// The solver's input through the public C++ API: small bars and raw tet meshes, anchors,
// handles with targets or transforms, general weighted points, coordinate pins, per-tet target
// maps and options (within the ranges the Python layer lets through). Bad input must come back
// as std::invalid_argument or Status::InvalidInput; a solve that ran must keep every tet
// un-inverted where the solver promises it (projected Newton, or a barrier metric).
#include <stdexcept>
#include <vector>

#include "fuzz_input.h"
#include "tetdeform/bar.h"
#include "tetdeform/constraints.h"
#include "tetdeform/metrics.h"
#include "tetdeform/objective.h"
#include "tetdeform/solver.h"

using namespace tetdeform;

namespace {

TetMesh mesh(FuzzedDataProvider& d) {
  if (d.ConsumeBool()) {
    const Points V = fuzz::points(d, 10);
    return TetMesh(V, fuzz::indexTable<Tets>(d, 8, static_cast<int>(V.rows())));
  }
  const int nx = d.ConsumeIntegralInRange(1, 3), ny = d.ConsumeIntegralInRange(1, 2),
            nz = d.ConsumeIntegralInRange(1, 3);
  const double s = fuzz::magnitude(d);
  return makeBar(nx, ny, nz, s, s * d.ConsumeFloatingPointInRange(0.01, 4.0),
                 s * d.ConsumeFloatingPointInRange(0.01, 4.0), d.ConsumeBool() ? 5 : 6);
}

std::vector<int> vertexList(FuzzedDataProvider& d, int count) {
  std::vector<int> v(d.ConsumeIntegralInRange(0, 6));
  for (int& i : v) i = fuzz::index(d, count);
  return v;
}

// Targets near the rest positions (a scaled displacement), or anywhere.
Points targets(FuzzedDataProvider& d, const TetMesh& m, const std::vector<int>& v) {
  Points T(v.size(), 3);
  const double reach = d.ConsumeFloatingPointInRange(0.0, 2.0) * fuzz::magnitude(d);
  for (size_t k = 0; k < v.size(); ++k)
    for (int c = 0; c < 3; ++c)
      T(k, c) = (v[k] >= 0 && v[k] < m.numVertices() ? m.rest()(v[k], c) : 0.0) +
                (d.ConsumeBool() ? reach * d.ConsumeFloatingPointInRange(-1.0, 1.0)
                                 : fuzz::coordinate(d));
  return T;
}

Mat4 transform(FuzzedDataProvider& d) {
  Mat4 M = Mat4::Identity();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c)
      M(r, c) += d.ConsumeBool() ? d.ConsumeFloatingPointInRange(-2.0, 2.0) : 0.0;
  return M;
}

Constraints constraints(FuzzedDataProvider& d, const TetMesh& m) {
  Constraints c;
  const int n = m.numVertices();
  for (int groups = d.ConsumeIntegralInRange(0, 4); groups > 0; --groups) {
    const std::vector<int> v = vertexList(d, n);
    switch (d.ConsumeIntegralInRange(0, 4)) {
      case 0: c.addAnchors(v, m.rest()); break;
      case 1: c.addHandle(v, targets(d, m, v)); break;
      case 2: c.addHandleTransform(v, transform(d), d.ConsumeBool() ? Mat4::Identity() : transform(d)); break;
      case 3: {
        std::vector<MeshPoint> points(v.size());
        for (MeshPoint& p : points)
          for (int k = 0; k < 4; ++k) {
            p.vertex[k] = d.ConsumeBool() ? -1 : fuzz::index(d, n);
            p.weight[k] = d.ConsumeFloatingPointInRange(-0.5, 1.5);
          }
        c.addPoints(points, targets(d, m, std::vector<int>(v.size(), -1)));
        break;
      }
      default: {
        std::vector<CoordinatePin> pins(v.size());
        for (size_t k = 0; k < v.size(); ++k) pins[k] = {v[k], d.ConsumeIntegralInRange(-1, 3)};
        c.addCoordinatePins(pins);
      }
    }
  }
  return c;
}

SolverOptions options(FuzzedDataProvider& d) {
  SolverOptions o;
  o.mode = d.ConsumeBool() ? SolverMode::ProjectedNewton : SolverMode::Paper;
  o.linear = d.PickValueInArray({LinearSolver::Auto, LinearSolver::Cholesky, LinearSolver::CG});
  o.cg_threshold = d.ConsumeIntegralInRange(0, 3000);
  o.max_iterations = d.ConsumeIntegralInRange(1, 12);
  o.gradient_tolerance = d.PickValueInArray({1e-6, 0.0, 1e-2});
  o.energy_tolerance = d.PickValueInArray({1e-10, 0.0, 1e-3});
  o.cg_max_iterations = d.ConsumeIntegralInRange(1, 200);
  o.coarse_grid = d.ConsumeBool();
  o.flip_safety = d.PickValueInArray({0.9, 1.0, 0.5, 1e-3});
  o.backtrack = d.PickValueInArray({0.5, 0.1, 0.9});
  o.exact_hessian_when_definite = d.ConsumeBool();
  o.max_stalled_steps = d.ConsumeIntegralInRange(1, 20);
  return o;
}

// Target maps near the identity, sometimes singular or reflecting (which must be refused).
std::vector<Mat3> tetScale(FuzzedDataProvider& d, const TetMesh& m) {
  if (d.ConsumeBool()) return {};
  std::vector<Mat3> U(m.numTets(), Mat3::Identity());
  for (Mat3& u : U)
    for (int k = 0; k < 9; ++k) u.data()[k] += d.ConsumeFloatingPointInRange(-1.0, 1.0) * d.ConsumeBool();
  return U;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  FuzzedDataProvider d(data, size);
  try {
    const TetMesh m = mesh(d);
    const Metric metric = d.PickValueInArray({Metric::LSD, Metric::IMR, Metric::ARAP, Metric::STRETCH});
    const double kappa = hasBarrier(metric) && d.ConsumeBool() ? d.ConsumeFloatingPointInRange(0.0, 10.0) : 0.0;
    const std::vector<Mat3> U = tetScale(d, m);
    const Objective objective(m, U.empty() ? deformationTerms(m) : scaledDeformationTerms(m, U),
                              metric, kappa);
    const Constraints c = constraints(d, m);
    const SolverOptions o = options(d);
    const SolveResult r = solve(objective, c, m.rest(), o);
    if (r.positions.rows() != m.numVertices()) __builtin_trap();
    if (r.status == Status::InvalidInput) {
      if (r.message.empty()) __builtin_trap();
      return 0;
    }
    if (o.mode == SolverMode::ProjectedNewton || hasBarrier(metric)) {
      if (!r.positions.allFinite()) __builtin_trap();
      if (computeMetrics(m, r.positions, metric, kappa, U).inverted != 0) __builtin_trap();
    }
  } catch (const std::invalid_argument&) {
  }
  return 0;
}
