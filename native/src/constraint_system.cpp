#include "constraint_system.h"

#include <Eigen/SVD>
#include <cmath>
#include <stdexcept>

namespace tetdeform {

namespace {

// The vertex of a point that is a vertex itself, or -1 for a weighted combination.
int singleVertex(const MeshPoint& p) {
  int v = -1, n = 0;
  for (int k = 0; k < 4; ++k)
    if (p.vertex[k] >= 0 && p.weight[k] != 0.0) {
      v = p.vertex[k];
      ++n;
      if (std::abs(p.weight[k] - 1.0) > 1e-12) return -1;
    }
  return n == 1 ? v : -1;
}

double rotationAngle(const Mat4& from, const Mat4& to) {
  Eigen::JacobiSVD<Mat3> a(from.topLeftCorner<3, 3>(), Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::JacobiSVD<Mat3> b(to.topLeftCorner<3, 3>(), Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Mat3 R =
      (b.matrixU() * b.matrixV().transpose()) * (a.matrixU() * a.matrixV().transpose()).transpose();
  return std::acos(std::clamp((R.trace() - 1.0) / 2.0, -1.0, 1.0));
}

}  // namespace

ConstraintSystem::ConstraintSystem(const Constraints& c, const Points& rest, const Points& start) {
  const int nv = static_cast<int>(rest.rows());
  fixed_.assign(nv, 0);
  fixed_point_.assign(nv, -1);
  for (size_t g = 0; g < c.groups.size(); ++g) {
    const PointGroup& group = c.groups[g];
    groups_.push_back(&group);
    if (!group.use_transform &&
        group.targets.rows() != static_cast<Eigen::Index>(group.points.size()))
      throw std::invalid_argument("constraint group " + std::to_string(g) + " has " +
                                  std::to_string(group.points.size()) + " points but " +
                                  std::to_string(group.targets.rows()) + " targets");
    if (!group.use_transform && !group.targets.allFinite())
      throw std::invalid_argument("constraint group " + std::to_string(g) +
                                  " has non-finite targets");
    Vec3 centre = Vec3::Zero();
    for (const MeshPoint& p : group.points) {
      for (int k = 0; k < 4; ++k)
        if (p.vertex[k] >= nv || (p.vertex[k] < 0 && p.weight[k] != 0.0))
          throw std::invalid_argument("constraint group " + std::to_string(g) + " names vertex " +
                                      std::to_string(p.vertex[k]) + " out of range");
      points_.push_back({p, static_cast<int>(g), p.position(start), p.position(rest)});
      centre += group.from.topLeftCorner<3, 3>() * points_.back().rest +
                group.from.topRightCorner<3, 1>();
    }
    pivot_.push_back(group.points.empty() ? centre : Vec3(centre / group.points.size()));
    if (group.use_transform)
      max_rotation_ = std::max(max_rotation_, rotationAngle(group.from, group.to));
  }

  for (size_t i = 0; i < points_.size(); ++i) {
    const int v = singleVertex(points_[i].p);
    if (v < 0) {
      rows_.push_back(static_cast<int>(i));
      continue;
    }
    if (fixed_[v])
      throw std::invalid_argument("vertex " + std::to_string(v) +
                                  " is constrained twice (do anchors and handles overlap?)");
    fixed_[v] = 1;
    fixed_point_[v] = static_cast<int>(i);
  }
  std::vector<char>& pinned = pinned_;
  pinned.assign(3 * nv, 0);
  for (const CoordinatePin& pin : c.pins) {
    if (pin.vertex >= nv)
      throw std::invalid_argument("coordinate pin names vertex " + std::to_string(pin.vertex) +
                                  " out of range");
    if (fixed_[pin.vertex])
      throw std::invalid_argument("vertex " + std::to_string(pin.vertex) +
                                  " is both pinned and constrained");
    pinned[3 * pin.vertex + pin.axis] = 1;
  }
  if (rows_.empty()) return;  // pins alone are masked in the assembled system (solver.cpp)
  reduced_ = true;

  // Linear rows act on the vertices K they name that are not fixed outright.
  k_index_.assign(nv, -1);
  for (int r : rows_)
    for (int k = 0; k < 4; ++k) {
      const int v = points_[r].p.vertex[k];
      if (v >= 0 && points_[r].p.weight[k] != 0.0 && !fixed_[v] && k_index_[v] < 0) {
        if (pinned[3 * v] || pinned[3 * v + 1] || pinned[3 * v + 2])
          throw std::invalid_argument("vertex " + std::to_string(v) +
                                      " is both pinned and in a point constraint");
        k_index_[v] = static_cast<int>(k_vertices_.size());
        k_vertices_.push_back(v);
      }
    }
  const int nk = static_cast<int>(k_vertices_.size()), m = static_cast<int>(rows_.size());
  Eigen::MatrixXd N(nk, 0);
  if (m > 0) {
    Eigen::MatrixXd C = Eigen::MatrixXd::Zero(m, nk);
    for (int i = 0; i < m; ++i)
      for (int k = 0; k < 4; ++k) {
        const int v = points_[rows_[i]].p.vertex[k];
        if (v >= 0 && k_index_[v] >= 0) C(i, k_index_[v]) += points_[rows_[i]].p.weight[k];
      }
    // C = U S V^T: the pseudo-inverse meets consistent targets exactly, and the columns of V
    // past the numerical rank span the motions of K that leave every row's point in place.
    Eigen::BDCSVD<Eigen::MatrixXd> svd(C, Eigen::ComputeThinU | Eigen::ComputeFullV);
    const Eigen::VectorXd& s = svd.singularValues();
    const double tol = 1e-10 * std::max(1.0, s.size() ? s(0) : 0.0);
    int rank = 0;
    while (rank < s.size() && s(rank) > tol) ++rank;
    C_pinv_ = svd.matrixV().leftCols(rank) * s.head(rank).cwiseInverse().asDiagonal() *
              svd.matrixU().leftCols(rank).transpose();
    N = svd.matrixV().rightCols(nk - rank);
  }

  // Z: a column per free coordinate of the other vertices (pinned ones have none), then the
  // null space of C per coordinate on K.
  std::vector<Eigen::Triplet<double>> z;
  int col = 0;
  for (int v = 0; v < nv; ++v)
    if (k_index_[v] < 0)
      for (int c3 = 0; c3 < 3; ++c3)
        if (!pinned[3 * v + c3]) z.emplace_back(3 * v + c3, col++, 1.0);
  for (int j = 0; j < N.cols(); ++j, col += 3)
    for (int kk = 0; kk < nk; ++kk)
      if (N(kk, j) != 0.0)
        for (int c3 = 0; c3 < 3; ++c3) z.emplace_back(3 * k_vertices_[kk] + c3, col + c3, N(kk, j));
  Z_.resize(3 * nv, col);
  Z_.setFromTriplets(z.begin(), z.end());
}

void ConstraintSystem::fixUnused(const std::vector<char>& used) {
  for (size_t v = 0; v < used.size(); ++v)
    if (!used[v] && (k_index_.empty() || k_index_[v] < 0)) fixed_[v] = 1;
}

Points ConstraintSystem::targets(double lambda) const {
  Points T(points_.size(), 3);
  std::vector<Mat4> path(groups_.size());
  for (size_t g = 0; g < groups_.size(); ++g)
    if (groups_[g]->use_transform)
      path[g] = interpolateTransform(groups_[g]->from, groups_[g]->to, lambda, pivot_[g]);
  std::vector<int> index_in_group(groups_.size(), 0);
  for (size_t i = 0; i < points_.size(); ++i) {
    const Point& p = points_[i];
    const PointGroup& g = *groups_[p.group];
    const int j = index_in_group[p.group]++;
    Vec3 t;
    if (g.use_transform) {
      // Follow the transform of the rest position, keeping whatever offset the start had from
      // the path's beginning and fading it out.
      auto apply = [&](const Mat4& M) -> Vec3 {
        return M.topLeftCorner<3, 3>() * p.rest + M.topRightCorner<3, 1>();
      };
      t = apply(path[p.group]) + (1.0 - lambda) * (p.start - apply(g.from));
    } else {
      t = p.start + lambda * (g.targets.row(j).transpose() - p.start);
    }
    T.row(i) = t.transpose();
  }
  return T;
}

Eigen::VectorXd ConstraintSystem::displacement(const Points& X, const Points& T) const {
  const int nv = static_cast<int>(X.rows());
  Eigen::VectorXd d = Eigen::VectorXd::Zero(3 * nv);
  for (int v = 0; v < nv; ++v)
    if (fixed_point_[v] >= 0) d.segment<3>(3 * v) = (T.row(fixed_point_[v]) - X.row(v)).transpose();
  if (rows_.empty()) return d;
  // Residual of each row after the fixed vertices have moved: C dK = T - position(X + d).
  Eigen::MatrixXd residual(rows_.size(), 3);
  for (size_t i = 0; i < rows_.size(); ++i) {
    const MeshPoint& p = points_[rows_[i]].p;
    Vec3 x = Vec3::Zero();
    for (int k = 0; k < 4; ++k)
      if (p.vertex[k] >= 0)
        x += p.weight[k] * (X.row(p.vertex[k]).transpose() + d.segment<3>(3 * p.vertex[k]));
    residual.row(i) = T.row(rows_[i]) - x.transpose();
  }
  const Eigen::MatrixXd dK = C_pinv_ * residual;
  for (size_t kk = 0; kk < k_vertices_.size(); ++kk)
    d.segment<3>(3 * k_vertices_[kk]) = dK.row(kk).transpose();
  return d;
}

}  // namespace tetdeform
