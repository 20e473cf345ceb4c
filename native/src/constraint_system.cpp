#include "constraint_system.h"

#include "meshing/union_find.h"

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/QR>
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

// A basis of the span of N's columns that is as sparse as the span allows: each column is 1 at
// one of a set of pivot rows (found by a column-pivoted QR of N^T) and 0 at the others, its
// entries below 1e-6 dropped (the rows then move by 4e-8 at most on the arm below, far within
// the handles' 1e-6). The eigenvectors themselves mix a group's null motions into columns dense
// over the group, and a dense column of Z makes the reduced Hessian Z^T H Z dense over it: a
// Resolution 128 Voxel Cage's arm (groups of 1950 vertices, 400 null motions each) passed 9 GB
// building it; with these columns it solves in 1.7 GB.
Eigen::MatrixXd sparseBasis(const Eigen::MatrixXd& N) {
  if (N.cols() == 0) return N;
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(N.transpose());
  Eigen::MatrixXd pivots(N.cols(), N.cols());
  for (Eigen::Index j = 0; j < N.cols(); ++j)
    pivots.row(j) = N.row(qr.colsPermutation().indices()(j));
  const Eigen::MatrixXd basis = N * pivots.partialPivLu().inverse();
  return (basis.array().abs() > 1e-6).select(basis, 0.0);
}

}  // namespace

ConstraintSystem::ConstraintSystem(const Constraints& c, const Points& rest, const Points& start) {
  const int nv = static_cast<int>(rest.rows());
  fixed_.assign(nv, 0);
  fixed_point_.assign(nv, -1);
  for (size_t g = 0; g < c.groups.size(); ++g)
    for (const MeshPoint& p : c.groups[g].points) {
      for (int k = 0; k < 4; ++k)
        if (p.vertex[k] >= nv || (p.vertex[k] < 0 && p.weight[k] != 0.0))
          throw std::invalid_argument("constraint group " + std::to_string(g) + " names vertex " +
                                      std::to_string(p.vertex[k]) + " out of range");
      points_.push_back({p, static_cast<int>(g), Vec3::Zero(), p.position(rest)});
    }
  setPath(c, start);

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
  std::vector<Eigen::Triplet<double>> entries;
  meshing::UnionFind linked(nk);
  for (int i = 0; i < m; ++i) {
    int first = -1;
    for (int k = 0; k < 4; ++k) {
      const int v = points_[rows_[i]].p.vertex[k];
      if (v < 0 || k_index_[v] < 0) continue;
      entries.emplace_back(i, k_index_[v], points_[rows_[i]].p.weight[k]);
      if (first >= 0) linked.unite(first, k_index_[v]);
      first = k_index_[v];
    }
  }
  C_.resize(m, nk);
  C_.setFromTriplets(entries.begin(), entries.end());
  // The rows couple only the vertices of nearby points: each connected group of K vertices is
  // solved on its own. Per group, the eigenvectors of C^T C with (numerically) zero eigenvalues
  // span the motions that leave every row's point in place, and the others give the
  // least-squares (minimum-norm) correction. A group of n vertices costs n^3 whatever its number
  // of rows, where an SVD of the rows cost rows * n^2 (seconds for thousands of points).
  std::vector<int> group_of(nk, -1);
  for (int kk = 0; kk < nk; ++kk) {
    const int root = linked.find(kk);
    if (group_of[root] < 0) {
      group_of[root] = static_cast<int>(groups_k_.size());
      groups_k_.emplace_back();
    }
    group_of[kk] = group_of[root];
    groups_k_[group_of[kk]].vertices.push_back(kk);
  }
  std::vector<int> local(nk);
  for (const KGroup& g : groups_k_)
    for (size_t i = 0; i < g.vertices.size(); ++i) local[g.vertices[i]] = static_cast<int>(i);
  std::vector<Eigen::MatrixXd> gram(groups_k_.size());
  for (size_t g = 0; g < groups_k_.size(); ++g)
    gram[g].setZero(groups_k_[g].vertices.size(), groups_k_[g].vertices.size());
  const SparseMatrix Ct = C_.transpose();  // column i: the K vertices of row i
  for (int i = 0; i < m; ++i)
    for (SparseMatrix::InnerIterator a(Ct, i); a; ++a)
      for (SparseMatrix::InnerIterator b(Ct, i); b; ++b)
        gram[group_of[a.row()]](local[a.row()], local[b.row()]) += a.value() * b.value();
  std::vector<Eigen::MatrixXd> null_space(groups_k_.size());
  for (size_t g = 0; g < groups_k_.size(); ++g) {
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(gram[g]);
    const Eigen::VectorXd& lambda = eig.eigenvalues();  // ascending
    const double tol = 1e-12 * std::max(1.0, lambda(lambda.size() - 1));
    int nulls = 0;
    while (nulls < lambda.size() && lambda(nulls) <= tol) ++nulls;
    const auto range = eig.eigenvectors().rightCols(lambda.size() - nulls);
    groups_k_[g].pinv = range * lambda.tail(lambda.size() - nulls).cwiseInverse().asDiagonal() *
                        range.transpose();
    null_space[g] = sparseBasis(eig.eigenvectors().leftCols(nulls));
    // Rows that fix every motion of their vertices fix the vertices: no reduced unknowns.
    if (nulls == 0)
      for (int kk : groups_k_[g].vertices) fixed_[k_vertices_[kk]] = 1;
    else
      needs_basis_ = true;
  }
  if (!needs_basis_) return;

  // Z: a column per free coordinate of the other vertices (pinned ones have none), then the
  // null space of C per coordinate on K.
  std::vector<Eigen::Triplet<double>> z;
  int col = 0;
  for (int v = 0; v < nv; ++v)
    if (k_index_[v] < 0 || fixed_[v])
      for (int c3 = 0; c3 < 3; ++c3)
        if (!pinned[3 * v + c3]) z.emplace_back(3 * v + c3, col++, 1.0);
  for (size_t g = 0; g < groups_k_.size(); ++g)
    for (int j = 0; j < null_space[g].cols(); ++j, col += 3)
      for (size_t i = 0; i < groups_k_[g].vertices.size(); ++i)
        if (null_space[g](i, j) != 0.0)
          for (int c3 = 0; c3 < 3; ++c3)
            z.emplace_back(3 * k_vertices_[groups_k_[g].vertices[i]] + c3, col + c3,
                           null_space[g](i, j));
  Z_.resize(3 * nv, col);
  Z_.setFromTriplets(z.begin(), z.end());
}

void ConstraintSystem::setPath(const Constraints& c, const Points& start) {
  for (size_t g = 0; g < c.groups.size(); ++g) {  // checked before anything changes
    const PointGroup& group = c.groups[g];
    if (!group.use_transform &&
        group.targets.rows() != static_cast<Eigen::Index>(group.points.size()))
      throw std::invalid_argument("constraint group " + std::to_string(g) + " has " +
                                  std::to_string(group.points.size()) + " points but " +
                                  std::to_string(group.targets.rows()) + " targets");
    if (!group.use_transform && !group.targets.allFinite())
      throw std::invalid_argument("constraint group " + std::to_string(g) +
                                  " has non-finite targets");
    if (group.use_transform && !(group.from.allFinite() && group.to.allFinite()))
      throw std::invalid_argument("constraint group " + std::to_string(g) +
                                  " has a non-finite transform");
  }
  groups_.clear();
  pivot_.clear();
  max_rotation_ = 0.0;
  size_t i = 0;
  for (size_t g = 0; g < c.groups.size(); ++g) {
    const PointGroup& group = c.groups[g];
    groups_.push_back(&group);
    Vec3 centre = Vec3::Zero();
    for (size_t j = 0; j < group.points.size(); ++j, ++i) {
      points_[i].start = points_[i].p.position(start);
      centre += group.from.topLeftCorner<3, 3>() * points_[i].rest +
                group.from.topRightCorner<3, 1>();
    }
    pivot_.push_back(group.points.empty() ? centre : Vec3(centre / group.points.size()));
    if (group.use_transform)
      max_rotation_ = std::max(max_rotation_, rotationAngle(group.from, group.to));
  }
}

void ConstraintSystem::retarget(const Constraints& c, const Points& start) {
  bool same = c.groups.size() == groups_.size();
  for (size_t g = 0; same && g < c.groups.size(); ++g)
    same = c.groups[g].use_transform == groups_[g]->use_transform &&
           c.groups[g].points.size() == groups_[g]->points.size();
  if (!same)
    throw std::invalid_argument(
        "the new constraints have other groups or points than the bound ones: bind again");
  setPath(c, start);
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
  const Eigen::MatrixXd Ctr = C_.transpose() * residual;
  for (const KGroup& g : groups_k_) {
    Eigen::MatrixXd r(g.vertices.size(), 3);
    for (size_t i = 0; i < g.vertices.size(); ++i) r.row(i) = Ctr.row(g.vertices[i]);
    const Eigen::MatrixXd dK = g.pinv * r;
    for (size_t i = 0; i < g.vertices.size(); ++i)
      d.segment<3>(3 * k_vertices_[g.vertices[i]]) = dK.row(i).transpose();
  }
  return d;
}

}  // namespace tetdeform
