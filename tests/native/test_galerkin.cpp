// The coarse operator's Galerkin kernel (issue 28): P^T A P from the pattern worked out once
// equals Eigen's Pt * (A * P) on the solver's own matrices, through changing values and patterns.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "../../native/src/constraint_system.h"
#include "../../native/src/linear_solver.h"
#include "bar_edits.h"
#include "tetdeform/bar.h"
#include "tetdeform/solver.h"

using namespace tetdeform;

namespace {

// Eigen's product, as the coarse correction computed it before the kernel.
SparseMatrix eigenGalerkin(const SparseMatrix& A, const SparseMatrix& P) {
  const SparseMatrix Pt = P.transpose();
  return SparseMatrix(Pt * (A * P)).triangularView<Eigen::Lower>();
}

// The kernel's result has Eigen's pattern, and its values to 1e-12 of the largest.
void expectSameProduct(const SparseMatrix& kernel, const SparseMatrix& eigen) {
  ASSERT_EQ(kernel.rows(), eigen.rows());
  ASSERT_EQ(kernel.nonZeros(), eigen.nonZeros());
  for (Eigen::Index c = 0; c <= eigen.cols(); ++c)
    ASSERT_EQ(kernel.outerIndexPtr()[c], eigen.outerIndexPtr()[c]);
  for (Eigen::Index k = 0; k < eigen.nonZeros(); ++k)
    ASSERT_EQ(kernel.innerIndexPtr()[k], eigen.innerIndexPtr()[k]);
  const double scale = SparseMatrix(eigen).coeffs().cwiseAbs().maxCoeff();
  ASSERT_GT(scale, 0.0);
  EXPECT_LE((SparseMatrix(kernel).coeffs() - SparseMatrix(eigen).coeffs()).cwiseAbs().maxCoeff(),
            1e-12 * scale);
}

// The solver's matrix and coarse space for constraints c on the bar: the Hessian (both
// triangles, as CG reads it) at X, in reduced unknowns Z^T H Z when the linear rows need them,
// and P as Session builds it.
struct CoarseProblem {
  SparseMatrix A, P;
};
CoarseProblem coarseProblem(const Objective& obj, const Constraints& c, const Points& X,
                            HessianKind kind) {
  const TetMesh& mesh = obj.mesh();
  ConstraintSystem cs(c, mesh.rest(), mesh.rest());
  Assembler assembler(obj, cs.fixed(), true);
  Eigen::VectorXd g;
  assembler.evaluate(X, &g, kind);
  CoarseProblem p{assembler.hessian(), gridCoarseSpace(mesh.rest(), cs.fixed())};
  if (cs.needsBasis()) {
    p.A = SparseMatrix(cs.basis().transpose() * p.A * cs.basis());
    p.P = SparseMatrix(cs.basis().transpose() * p.P);
  }
  return p;
}

}  // namespace

TEST(Galerkin, KernelEqualsEigensProductOnTheBarEdits) {
  // Each edit: the Hessian at rest and at the solved positions (projected and exact) through one
  // kernel, so its numeric pass is reused on new values of one pattern.
  const TetMesh bar = makeBarWithTets(3000);
  const Objective obj(bar, Metric::LSD);
  for (const test::BarEdit& edit : test::barEdits()) {
    SCOPED_TRACE(edit.name);
    const Constraints c = test::barConstraints(bar, edit.transform);
    const SolveResult r = solve(obj, c, bar.rest());
    ASSERT_EQ(r.status, Status::Converged) << r.message;
    const CoarseProblem rest = coarseProblem(obj, c, bar.rest(), HessianKind::Projected);
    GalerkinProduct kernel(rest.P);
    ASSERT_GT(rest.P.cols(), 30);
    ASSERT_TRUE(hasBlockStructure(rest.A));
    expectSameProduct(kernel.compute(rest.A), eigenGalerkin(rest.A, rest.P));
    for (HessianKind kind : {HessianKind::Projected, HessianKind::Exact}) {
      const SparseMatrix A = coarseProblem(obj, c, r.positions, kind).A;
      expectSameProduct(kernel.compute(A), eigenGalerkin(A, rest.P));
    }
  }
}

TEST(Galerkin, KernelEqualsEigensProductInReducedUnknownsAndOnANewPattern) {
  // Points at the centres of top tets leave their vertices partly free: the system is Z^T H Z
  // with the coarse space Z^T P, whose rows mix grid nodes. Then the lower triangle alone (a
  // new pattern, not of 3x3 blocks: the kernel's scalar path) makes it work its pattern out
  // again.
  const TetMesh bar = makeBarWithTets(3000);
  const Objective obj(bar, Metric::LSD);
  Constraints c;
  c.addAnchors(verticesWhere(bar, 2, 0.0), bar.rest());
  std::vector<MeshPoint> points;
  for (int t = 0; t < bar.numTets() && points.size() < 12; ++t) {
    MeshPoint p;
    bool top = true;
    for (int a = 0; a < 4; ++a) {
      p.vertex[a] = bar.tets()(t, a);
      p.weight[a] = 0.25;
      top = top && bar.rest()(p.vertex[a], 2) > 3.7;
    }
    if (top && t % 3 == 0) points.push_back(p);
  }
  Points targets(points.size(), 3);
  const Mat4 T = test::barEdits()[2].transform;  // the bend
  for (size_t i = 0; i < points.size(); ++i)
    targets.row(i) =
        (T.topLeftCorner<3, 3>() * points[i].position(bar.rest()) + T.topRightCorner<3, 1>())
            .transpose();
  c.addPoints(points, targets);
  ASSERT_TRUE(ConstraintSystem(c, bar.rest(), bar.rest()).needsBasis());
  const SolveResult r = solve(obj, c, bar.rest());
  ASSERT_EQ(r.status, Status::Converged) << r.message;
  const CoarseProblem p = coarseProblem(obj, c, r.positions, HessianKind::Projected);
  GalerkinProduct kernel(p.P);
  expectSameProduct(kernel.compute(p.A), eigenGalerkin(p.A, p.P));
  const SparseMatrix lower = p.A.triangularView<Eigen::Lower>();
  ASSERT_FALSE(hasBlockStructure(lower));
  expectSameProduct(kernel.compute(lower), eigenGalerkin(lower, p.P));
  expectSameProduct(kernel.compute(p.A), eigenGalerkin(p.A, p.P));
}
