// The volume term per part (Objective::averageVolume) and the pressure term of the energies it
// goes through: every derivative against finite differences, the projected Hessian (sparse part
// plus the low-rank part) positive semi-definite, the barrier kept, kappa 0 the plain metric, and
// Cholesky (Woodbury) and CG (the low rank in the product) solving to the same minimiser.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <random>

#include "../../native/src/assembly.h"
#include "bar_edits.h"
#include "test_util.h"
#include "tetdeform/energy.h"
#include "tetdeform/metrics.h"
#include "tetdeform/solver.h"

using namespace tetdeform;

namespace {

const Metric kBarriers[] = {Metric::LSD, Metric::IMR};

Mat3 perturbed(const Mat3& J, int i, double h) {
  Mat3 K = J;
  K.data()[i] += h;
  return K;
}

// A 2 x 2 x 8 bar (96 tets a half), its upper half given a scale target (two parts: one piece, two
// det U; and tet 0 a third det U of its own), and positions deformed smoothly and jittered,
// flip-free.
struct Scene {
  TetMesh mesh = makeBar(2, 2, 8, 1.0, 1.0, 2.0);
  std::vector<Mat3> U;
  Points X;
  Scene() {
    for (int t = 0; t < mesh.numTets(); ++t) {
      double z = 0.0;
      for (int a = 0; a < 4; ++a) z += mesh.rest()(mesh.tets()(t, a), 2) / 4.0;
      U.push_back(z > 1.0 ? Mat3(Vec3(1.3, 1.1, 0.9).asDiagonal()) : Mat3::Identity());
    }
    U[0] = Vec3(1.05, 1.0, 1.0).asDiagonal();  // alone in its part: the per-tet term
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(-0.03, 0.03);
    X = mesh.rest();
    for (int v = 0; v < X.rows(); ++v) {
      const double z = X(v, 2);
      X(v, 0) += 0.2 * z * z + u(rng);
      X(v, 1) += u(rng);
      X(v, 2) *= 1.15;
      X(v, 2) += u(rng);
    }
  }
  Objective objective(Metric m, double kappa) const {
    Objective obj(mesh, scaledDeformationTerms(mesh, U), m, kappa);
    obj.averageVolume();
    return obj;
  }
};

// Energy, gradient and the dense Hessian (sparse part plus Q C Q^T) of obj at X.
double assemble(const Objective& obj, const Points& X, HessianKind kind, Eigen::VectorXd& g,
                Eigen::MatrixXd& H) {
  Assembler a(obj, std::vector<char>(obj.mesh().numVertices(), 0), true);
  const double E = a.evaluate(X, &g, kind);
  H = Eigen::MatrixXd(a.hessian());
  if (a.lowRank().cols())
    H += a.lowRank() * a.lowRankScale().asDiagonal() * a.lowRank().transpose();
  return E;
}

}  // namespace

TEST(VolumeParts, PressureTermDerivativesMatchFiniteDifferences) {
  // Psi + p det J with p of either sign, on its own and with the per-tet term.
  std::mt19937 rng(11);
  for (Metric m : {Metric::LSD, Metric::IMR, Metric::ARAP, Metric::STRETCH})
    for (double p : {-2.5, 1.7})
      for (int trial = 0; trial < 10; ++trial) {
        const Mat3 J = test::randomJ(rng);
        const double k = trial % 2 ? 3.0 : 0.0;
        auto value = [&](const Mat3& K) { return energyValue(m, K, k) + p * K.determinant(); };
        double psi;
        Mat3 P;
        Mat9 H;
        ASSERT_TRUE(energyGradient(m, J, psi, P, k, p));
        ASSERT_TRUE(energyHessian(m, J, H, k, p));
        EXPECT_NEAR(psi, value(J), 1e-12 * std::max(1.0, std::abs(psi)));
        const double h = 1e-6;
        for (int i = 0; i < 9; ++i) {
          const double fd = (value(perturbed(J, i, h)) - value(perturbed(J, i, -h))) / (2 * h);
          EXPECT_NEAR(P.data()[i], fd, 1e-6 * std::max(1.0, std::abs(fd))) << metricName(m);
          Mat3 Pp, Pm;
          energyGradient(m, perturbed(J, i, h), psi, Pp, k, p);
          energyGradient(m, perturbed(J, i, -h), psi, Pm, k, p);
          const Mat3 col = (Pp - Pm) / (2 * h);
          for (int j = 0; j < 9; ++j)
            EXPECT_NEAR(H(j, i), col.data()[j], 1e-5 * std::max(1.0, std::abs(H(j, i))))
                << metricName(m) << " entry " << j << "," << i;
        }
        // The analytic projection is the numeric clamp of the exact Hessian, and PSD.
        Mat9 Hp;
        ASSERT_TRUE(energyProjected(m, J, psi, P, Hp, k, p));
        const Mat9 ref = clampEigenvalues(H);
        EXPECT_LE((Hp - ref).norm(), 1e-8 * std::max(1.0, ref.norm())) << metricName(m);
        EXPECT_GE(Eigen::SelfAdjointEigenSolver<Mat9>(Hp).eigenvalues().minCoeff(),
                  -1e-9 * Hp.norm());
      }
}

TEST(VolumeParts, EnergyIsThePartsVolumeTerm) {
  const Scene s;
  for (Metric m : kBarriers) {
    const Objective obj = s.objective(m, 4.0);
    ASSERT_TRUE(obj.averagesVolume());
    EXPECT_EQ(obj.numVolumeGroups(), 2);  // one piece, two target volumes
    // sum_k w_k Psi_k + sum_g W_g kappa (log r_g)^2 + tet 0's w_0 kappa (log det J_0)^2.
    const Objective plain(s.mesh, scaledDeformationTerms(s.mesh, s.U), m);
    EXPECT_EQ(obj.termStiffness(0), 4.0);
    EXPECT_EQ(obj.termStiffness(1), 0.0);
    double expected = plain.energy(s.X) +
                      obj.terms()[0].weight * 4.0 *
                          std::pow(std::log(obj.deformationGradient(s.X, 0).determinant()), 2);
    for (int g = 0; g < obj.numVolumeGroups(); ++g) {
      double w = 0.0, v = 0.0;
      for (auto [k, end] = obj.groupTerms(g); k != end; ++k) {
        w += obj.terms()[*k].weight;
        v += obj.terms()[*k].weight * obj.deformationGradient(s.X, *k).determinant();
      }
      expected += w * 4.0 * std::pow(std::log(v / w), 2);
    }
    EXPECT_NEAR(obj.energy(s.X), expected, 1e-13 * expected);
    // The terms' energies add up to it, and the assembler's energy is the same.
    const std::vector<double> e = obj.termEnergies(s.X);
    double sum = 0.0;
    for (size_t k = 0; k < e.size(); ++k) sum += obj.terms()[k].weight * e[k];
    EXPECT_NEAR(sum, expected, 1e-13 * expected);
    Eigen::VectorXd g;
    Eigen::MatrixXd H;
    EXPECT_NEAR(assemble(obj, s.X, HessianKind::Projected, g, H), expected, 1e-13 * expected);
    // The metrics report it.
    EXPECT_NEAR(computeMetrics(s.mesh, s.X, m, 4.0, s.U, true).energy, expected, 1e-13 * expected);
  }
}

TEST(VolumeParts, GradientAndExactHessianMatchFiniteDifferences) {
  const Scene s;
  for (Metric m : kBarriers) {
    SCOPED_TRACE(metricName(m));
    const Objective obj = s.objective(m, kDefaultVolumeStiffness);
    Eigen::VectorXd g;
    Eigen::MatrixXd H;
    assemble(obj, s.X, HessianKind::Exact, g, H);
    const double h = 1e-6;
    for (int r = 0; r < s.X.size(); ++r) {
      Points Xp = s.X, Xm = s.X;
      Xp.data()[r] += h;
      Xm.data()[r] -= h;
      const int i = r;  // Points are row-major, so coordinate r is g's row r
      const double fd = (obj.energy(Xp) - obj.energy(Xm)) / (2 * h);
      EXPECT_NEAR(g(i), fd, 1e-7 * (1 + std::abs(fd))) << "coordinate " << r;
      Eigen::VectorXd gp, gm;
      Eigen::MatrixXd unused;
      assemble(obj, Xp, HessianKind::None, gp, unused);
      assemble(obj, Xm, HessianKind::None, gm, unused);
      const Eigen::VectorXd col = (gp - gm) / (2 * h);
      EXPECT_LT((H.col(i) - col).norm(), 1e-5 * (1 + col.norm())) << "column " << i;
    }
  }
}

TEST(VolumeParts, ProjectedHessianIsPositiveSemiDefinite) {
  // Also with the upper part grown past e times its target (its curvature negative, dropped).
  Scene s;
  for (const double grow : {1.0, 1.6}) {
    for (int v = 0; v < s.X.rows(); ++v)
      if (s.mesh.rest()(v, 2) > 1.0) s.X.row(v) *= grow;
    for (Metric m : kBarriers) {
      const Objective obj = s.objective(m, kDefaultVolumeStiffness);
      Eigen::VectorXd g, hdx;
      Eigen::MatrixXd H;
      assemble(obj, s.X, HessianKind::Projected, g, H);
      const double lowest = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(H).eigenvalues()(0);
      EXPECT_GT(lowest, -1e-10 * H.diagonal().maxCoeff()) << metricName(m) << " grow " << grow;
      // H dx includes the low-rank part.
      Assembler a(obj, std::vector<char>(s.mesh.numVertices(), 0), true);
      const Eigen::VectorXd dx = Eigen::VectorXd::LinSpaced(H.rows(), -1.0, 1.0);
      a.evaluate(s.X, &g, HessianKind::Projected, &dx, &hdx);
      EXPECT_LT((hdx - H * dx).norm(), 1e-10 * (H * dx).norm());
    }
  }
}

TEST(VolumeParts, BarrierAndZeroStiffness) {
  Scene s;
  // kappa 0: no parts, the plain metric bit for bit.
  const Objective zero = s.objective(Metric::LSD, 0.0);
  EXPECT_FALSE(zero.averagesVolume());
  EXPECT_EQ(zero.energy(s.X),
            Objective(s.mesh, scaledDeformationTerms(s.mesh, s.U), Metric::LSD).energy(s.X));
  // One inverted tet makes the energy +inf, though its part's mean volume stays positive.
  const Objective obj = s.objective(Metric::LSD, kDefaultVolumeStiffness);
  const int v = s.mesh.tets()(0, 0);
  const Vec3 c =
      (s.X.row(s.mesh.tets()(0, 1)) + s.X.row(s.mesh.tets()(0, 2)) + s.X.row(s.mesh.tets()(0, 3)))
          .transpose() /
      3.0;
  s.X.row(v) = (2.0 * c - s.X.row(v).transpose()).transpose();  // through the opposite face
  ASSERT_LT(obj.deformationGradient(s.X, 0).determinant(), 0.0);
  EXPECT_EQ(obj.energy(s.X), std::numeric_limits<double>::infinity());
  Eigen::VectorXd g;
  Eigen::MatrixXd H;
  EXPECT_EQ(assemble(obj, s.X, HessianKind::Projected, g, H),
            std::numeric_limits<double>::infinity());
}

TEST(VolumeParts, CholeskyAndConjugateGradientsAgree) {
  // The 1 x 1 x 4 bar elongated 37.5%: Cholesky takes the part through Woodbury's identity, CG
  // in its product; both converge, flip-free, to one minimiser that keeps the volume.
  const TetMesh bar = makeBar(4, 4, 16, 1.0, 1.0, 4.0, 6);
  Objective obj(bar, Metric::LSD, kDefaultVolumeStiffness);
  obj.averageVolume();
  const Constraints c = test::barConstraints(bar, test::barEdits()[0].transform);
  SolverOptions cholesky, cg;
  cholesky.linear = LinearSolver::Cholesky;
  cg.linear = LinearSolver::CG;
  cg.cg_tolerance = 1e-8;
  const SolveResult a = solve(obj, c, bar.rest(), cholesky), b = solve(obj, c, bar.rest(), cg);
  for (const SolveResult* r : {&a, &b}) {
    EXPECT_EQ(r->status, Status::Converged) << r->message;
    const ResultMetrics q =
        computeMetrics(bar, r->positions, Metric::LSD, kDefaultVolumeStiffness, {}, true);
    EXPECT_EQ(q.inverted, 0);
    EXPECT_LE(r->handle_error, 1e-6);
    EXPECT_NEAR(q.volume_ratio, 1.0, 0.02);
    EXPECT_NEAR(q.energy, r->energy, 1e-12 * r->energy);
  }
  EXPECT_LT((a.positions - b.positions).cwiseAbs().maxCoeff(), 1e-5);
}
