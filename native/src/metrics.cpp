#include "tetdeform/metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "parallel.h"

namespace tetdeform {

ResultMetrics computeMetrics(const TetMesh& mesh, const Points& X, Metric m, double kappa,
                             const std::vector<Mat3>& scale) {
  ResultMetrics r;
  const int nt = mesh.numTets();
  const bool scaled = !scale.empty();
  if (scaled && static_cast<int>(scale.size()) != nt)
    throw std::invalid_argument("computeMetrics: need one scale matrix per tet");
  r.tet_energy.resize(nt);
  double volume = 0.0, stretch_num = 0.0, stretch_den = 0.0, energy = 0.0;
  double min_det = std::numeric_limits<double>::infinity(), max_det = -min_det, max_energy = 0.0;
  int inverted = 0;
#pragma omp parallel for schedule(static) reduction(+ : volume, stretch_num, stretch_den, energy, inverted) \
    reduction(min : min_det) reduction(max : max_det, max_energy) if (nt >= kParallelMinimum)
  for (int t = 0; t < nt; ++t) {
    const Mat3 J = edgeMatrix(X, mesh.tets(), t) * mesh.restInverse(t);
    const double det = J.determinant(), vol = mesh.restVolume(t);
    const double psi = energyValue(m, scaled ? Mat3(J * scale[t].inverse()) : J, kappa);
    r.tet_energy[t] = psi;
    volume += det * vol;
    // Table 2 of the paper: L2(J) = sqrt(||J||^2 / 3), weighted by deformed volume det(J) |e|.
    stretch_num += std::sqrt(J.squaredNorm() / 3.0) * det * vol;
    stretch_den += det * vol;
    energy += vol * psi;
    min_det = std::min(min_det, det);
    max_det = std::max(max_det, det);
    max_energy = std::max(max_energy, psi);
    if (det <= 0.0) ++inverted;
  }
  const double total = mesh.totalRestVolume();
  r.volume_ratio = volume / total;
  r.stretch = stretch_num / stretch_den;
  r.min_det = min_det;
  r.max_det = max_det;
  r.inverted = inverted;
  r.energy = energy / total;
  r.max_energy = max_energy;
  return r;
}

double handleError(const Constraints& c, const Points& X, const Points& rest) {
  double err = 0.0;
  for (const PointGroup& g : c.groups)
    for (size_t i = 0; i < g.points.size(); ++i) {
      Vec3 target;
      if (g.use_transform) {
        const Vec3 r = g.points[i].position(rest);
        target = g.to.topLeftCorner<3, 3>() * r + g.to.topRightCorner<3, 1>();
      } else {
        target = g.targets.row(i).transpose();
      }
      err = std::max(err, (g.points[i].position(X) - target).norm());
    }
  return err;
}

}  // namespace tetdeform
