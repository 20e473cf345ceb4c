// Deformation learning (Eqs. 8-9): the weight derivatives against finite differences, the
// blend's definiteness bound, and the paper's Fig. 8 on a bar.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include "../../native/src/assembly.h"
#include "bar_edits.h"
#include "tetdeform/bar.h"
#include "tetdeform/learning.h"
#include "tetdeform/meshik.h"
#include "tetdeform/metrics.h"
#include "tetdeform/solver.h"

namespace tetdeform {
namespace {

// X turned about the bar's axis (x = y = 0.5) by phi(z) radians at height z.
template <class Angle>
Points twistBar(const Points& X, Angle phi) {
  Points Y = X;
  for (int v = 0; v < X.rows(); ++v) {
    const double a = phi(X(v, 2)), x = X(v, 0) - 0.5, y = X(v, 1) - 0.5;
    Y(v, 0) = 0.5 + std::cos(a) * x - std::sin(a) * y;
    Y(v, 1) = 0.5 + std::sin(a) * x + std::cos(a) * y;
  }
  return Y;
}

double smoothstep(double s) {
  s = std::clamp(s, 0.0, 1.0);
  return s * s * (3 - 2 * s);
}

// The rotation angle (degrees) of the best rigid fit (Kabsch) of the rows `rows` of A onto
// those of B.
double turnDegrees(const Points& A, const Points& B, const std::vector<int>& rows) {
  Vec3 ca = Vec3::Zero(), cb = Vec3::Zero();
  for (int v : rows) {
    ca += A.row(v).transpose() / rows.size();
    cb += B.row(v).transpose() / rows.size();
  }
  Mat3 H = Mat3::Zero();
  for (int v : rows) H += (A.row(v).transpose() - ca) * (B.row(v).transpose() - cb).transpose();
  Eigen::JacobiSVD<Mat3> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat3 D = Mat3::Identity();
  D(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0 ? -1.0 : 1.0;
  const Mat3 R = svd.matrixV() * D * svd.matrixU().transpose();
  return std::acos(std::clamp((R.trace() - 1) / 2, -1.0, 1.0)) * 180.0 / M_PI;
}

int invertedTets(const TetMesh& mesh, const Points& X) {
  int n = 0;
  for (int t = 0; t < mesh.numTets(); ++t)
    n += !(edgeMatrix(X, mesh.tets(), t).determinant() > 0.0);
  return n;
}

double maxDistance(const Points& A, const Points& B) {
  return (A - B).rowwise().norm().maxCoeff();
}

struct Evaluation {
  double energy;
  Eigen::VectorXd gx;
  BlendDerivatives b;
};

Evaluation evaluate(Objective& obj, const Points& X, const Eigen::VectorXd& w, HessianKind kind,
                    SparseMatrix* H = nullptr) {
  obj.setWeights(w);
  Assembler a(obj, std::vector<char>(obj.mesh().numVertices(), 0), true);
  Evaluation e;
  e.energy = a.evaluate(X, &e.gx, kind, nullptr, nullptr, &e.b);
  if (H) *H = a.hessian();
  return e;
}

// A small bar, two examples (a half arc bend and a twist) and a perturbed bent state.
class Learning : public ::testing::Test {
 protected:
  Learning() : mesh_(makeBar(2, 2, 4, 1.0, 1.0, 2.0)) {
    examples_ = {bendBar(mesh_.rest(), 2.0, M_PI / 4), twistAboutVertical(mesh_.rest(), 60.0, 2.0)};
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(-0.03, 0.03);
    X_ = bendBar(mesh_.rest(), 2.0, 0.5);
    for (int i = 0; i < X_.size(); ++i) X_.data()[i] += u(rng);
  }
  // Every derivative the assembler gives against finite differences of the energy (and of
  // its gradients) at X_ and weights that do not sum to 1.
  void checkDerivatives(Objective obj) const;
  TetMesh mesh_;
  std::vector<Points> examples_;
  Points X_;
};

void Learning::checkDerivatives(Objective obj) const {
  const Eigen::Vector3d w(0.5, 0.4, 0.3);
  const Evaluation e = evaluate(obj, X_, w, HessianKind::Exact);
  ASSERT_TRUE(std::isfinite(e.energy));
  const double h = 1e-6;
  for (int r = 0; r < X_.size(); r += 5) {  // dE/dx
    Points Xp = X_, Xm = X_;
    Xp.data()[r] += h;
    Xm.data()[r] -= h;
    const double fd = (obj.energy(Xp) - obj.energy(Xm)) / (2 * h);
    EXPECT_NEAR(e.gx(r), fd, 1e-7 * (1 + std::abs(fd))) << "coordinate " << r;
  }
  for (int i = 0; i < 3; ++i) {
    const Eigen::Vector3d wp = w + h * Eigen::Vector3d::Unit(i), wm = w - h * Eigen::Vector3d::Unit(i);
    const Evaluation ep = evaluate(obj, X_, wp, HessianKind::Exact);
    const Evaluation em = evaluate(obj, X_, wm, HessianKind::Exact);
    EXPECT_NEAR(e.b.gradient(i), (ep.energy - em.energy) / (2 * h), 1e-7);
    const Eigen::VectorXd ww = (ep.b.gradient - em.b.gradient) / (2 * h);
    for (int j = 0; j < 3; ++j) EXPECT_NEAR(e.b.ww(j, i), ww(j), 1e-6 * (1 + std::abs(ww(j))));
    // d2E/dx dw_i: the change of the position gradient with w_i ...
    const Eigen::VectorXd xw = (ep.gx - em.gx) / (2 * h);
    EXPECT_LT((e.b.xw.col(i) - xw).norm(), 1e-6 * (1 + xw.norm()));
  }
  // ... and of the weight gradient with each position (the same block, transposed).
  for (int r = 0; r < X_.size(); r += 7) {
    Points Xp = X_, Xm = X_;
    Xp.data()[r] += h;
    Xm.data()[r] -= h;
    const Eigen::VectorXd dg = (evaluate(obj, Xp, w, HessianKind::None).b.gradient -
                                evaluate(obj, Xm, w, HessianKind::None).b.gradient) /
                               (2 * h);
    EXPECT_LT((e.b.xw.row(r).transpose() - dg).norm(), 1e-6 * (1 + dg.norm())) << "row " << r;
  }
}

// Plain LSD and with the add-on's volume term (kappa (log det J)^2 on J = F M(w), the volume
// relative to the blended target's): both in the positions and in the weights.
TEST_F(Learning, WeightGradientAndHessiansMatchFiniteDifferences) {
  for (const double kappa : {0.0, kDefaultVolumeStiffness}) {
    SCOPED_TRACE(kappa);
    checkDerivatives(learningObjective(mesh_, mesh_, examples_, true, Metric::LSD, kappa));
  }
}

TEST_F(Learning, ProjectedJointHessianIsPositiveSemiDefinite) {
  for (const double kappa : {0.0, kDefaultVolumeStiffness}) {
    SCOPED_TRACE(kappa);
    Objective obj = learningObjective(mesh_, mesh_, examples_, true, Metric::LSD, kappa);
    SparseMatrix H;
    const Evaluation e =
        evaluate(obj, X_, Eigen::Vector3d(0.2, 0.9, 0.4), HessianKind::Projected, &H);
    const int m = static_cast<int>(H.rows());
    Eigen::MatrixXd K(m + 3, m + 3);
    K.topLeftCorner(m, m) = Eigen::MatrixXd(H);
    K.topRightCorner(m, 3) = e.b.xw;
    K.bottomLeftCorner(3, m) = e.b.xw.transpose();
    K.bottomRightCorner(3, 3) = e.b.ww;
    const double lowest = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(K).eigenvalues()(0);
    EXPECT_GT(lowest, -1e-10 * K.diagonal().maxCoeff());
  }
}

TEST_F(Learning, BlendBoundIsWhereTheFirstBlendTurnsSingular) {
  Objective obj = learningObjective(mesh_, mesh_, examples_, true, Metric::LSD);
  const Eigen::Vector3d dw(-1.0, 0.2, -0.3);  // away from the rest pose: some blend degenerates
  const double t = obj.blendBound(dw, 1e6);
  ASSERT_LT(t, 1e6);
  double lowest_before = 1e300, lowest_after = 1e300;
  for (int k = 0; k < static_cast<int>(obj.terms().size()); ++k) {
    const Eigen::Vector3d w = obj.weights();
    lowest_before = std::min(lowest_before, Eigen::SelfAdjointEigenSolver<Mat3>(
                                                obj.blend(k, w + (1 - 1e-9) * t * dw))
                                                .eigenvalues()(0));
    lowest_after = std::min(lowest_after, Eigen::SelfAdjointEigenSolver<Mat3>(
                                              obj.blend(k, w + (1 + 1e-6) * t * dw))
                                              .eigenvalues()(0));
  }
  EXPECT_GT(lowest_before, 0.0);
  EXPECT_LT(lowest_after, 0.0);
  EXPECT_THROW(obj.setWeights(obj.weights() + 1.01 * t * dw), std::invalid_argument);
}

// The constraints of the bar edits: bottom end anchored, top end moved to `top` (#V by 3 of
// which the top end's rows are used).
Constraints topTo(const TetMesh& bar, const Points& top, double L) {
  const std::vector<int> handle = verticesWhere(bar, 2, L);
  Points targets(handle.size(), 3);
  for (size_t k = 0; k < handle.size(); ++k) targets.row(k) = top.row(handle[k]);
  Constraints c;
  c.addAnchors(verticesWhere(bar, 2, 0.0), bar.rest());
  c.addHandle(handle, targets);
  return c;
}

// The stretch of Table 2 of positions X of bar.
double stretchOf(const TetMesh& bar, const Points& X) {
  return computeMetrics(bar, X, Metric::LSD).stretch;
}

// MeshIK (the paper's comparison) with the bottom end anchored and the top end at `top` (the
// rows of the top vertices are used).
MeshIKResult meshikEdit(const TetMesh& bar, const std::vector<Points>& examples, const Points& top,
                        double L) {
  std::vector<int> fixed = verticesWhere(bar, 2, 0.0);
  const std::vector<int> handle = verticesWhere(bar, 2, L);
  fixed.insert(fixed.end(), handle.begin(), handle.end());
  Points targets(fixed.size(), 3);
  for (size_t k = 0; k < fixed.size(); ++k) targets.row(k) = top.row(fixed[k]);
  const MeshIKResult r = MeshIK(bar, examples, fixed).solve(targets);
  EXPECT_EQ(r.status, Status::Converged) << r.message;
  return r;
}

// Fig. 8: examples rest + the bar bent 90 degrees at an elbow; the handle moved to where the
// bent example has its top face.
TEST(LearningFigures, ReproducesTheBentExampleWherePlainDeformationDoesNot) {
  const double L = 4.0;
  const TetMesh bar = makeBar(3, 3, 12, 1.0, 1.0, L);
  const Points bent = bendBar(bar.rest(), L, M_PI / 2, true);
  const SolverOptions opt;

  const SolveResult plain = solve(Objective(bar, Metric::LSD), topTo(bar, bent, L), bar.rest(), opt);
  ASSERT_EQ(plain.status, Status::Converged) << plain.message;
  const double plain_error = maxDistance(plain.positions, bent);

  const Objective learned_obj = learningObjective(bar, bar, {bent}, true, Metric::LSD);
  const SolveResult learned = solve(learned_obj, topTo(bar, bent, L), bar.rest(), opt);
  ASSERT_EQ(learned.status, Status::Converged) << learned.message;
  EXPECT_EQ(invertedTets(bar, learned.positions), 0);
  const double error = maxDistance(learned.positions, bent);
  std::printf("Fig. 8: learned error %.2e, plain %.3f (bar length %.0f); weights %.4f %.4f; "
              "%d iterations (plain %d)\n",
              error, plain_error, L, learned.weights(0), learned.weights(1), learned.iterations,
              plain.iterations);
  EXPECT_LT(error, 0.01 * L);
  EXPECT_GT(plain_error, 0.05 * L);
  EXPECT_NEAR(learned.weights(1), 1.0, 1e-3);
  // MeshIK reproduces an example it can reach exactly too; the two differ part-way (below).
  EXPECT_LT(maxDistance(meshikEdit(bar, {bent}, bent, L).positions, bent), 0.01 * L);

  // Part-way: the top face where a 45 degree elbow has it gives a shape in between.
  const Points half = bendBar(bar.rest(), L, M_PI / 4, true);
  const SolveResult between = solve(learned_obj, topTo(bar, half, L), bar.rest(), opt);
  ASSERT_EQ(between.status, Status::Converged) << between.message;
  EXPECT_EQ(invertedTets(bar, between.positions), 0);
  EXPECT_GT(between.weights(1), 0.2);
  EXPECT_LT(between.weights(1), 0.8);
  EXPECT_LT(maxDistance(between.positions, half), maxDistance(plain.positions, bent));
  const MeshIKResult meshik = meshikEdit(bar, {bent}, half, L);
  std::printf("Fig. 8 part-way: weights %.4f %.4f, error against the 45 degree elbow %.3f; "
              "stretch: learned %.4f, MeshIK %.4f (%d inverted), plain %.4f\n",
              between.weights(0), between.weights(1), maxDistance(between.positions, half),
              stretchOf(bar, between.positions), stretchOf(bar, meshik.positions),
              meshik.inverted,
              stretchOf(bar, solve(Objective(bar, Metric::LSD), topTo(bar, half, L), bar.rest())
                                 .positions));

  // Past the example (135 degrees with the 90 degree example) the weights extrapolate, and the
  // bar keeps its volume (0.9987). With weights free to scale (sum 1.035 before issue 26) it
  // shrank to 0.920, and Table 2's stretch, which rewards compression, was 1.011 against
  // MeshIK's 1.032; now it is 1.042 (part-way 1.0040 against 1.0043).
  const Points far = bendBar(bar.rest(), L, 0.75 * M_PI, true);
  const SolveResult beyond = solve(learned_obj, topTo(bar, far, L), bar.rest(), opt);
  ASSERT_EQ(beyond.status, Status::Converged) << beyond.message;
  EXPECT_EQ(invertedTets(bar, beyond.positions), 0);
  EXPECT_GT(beyond.weights(1), 1.2);
  const MeshIKResult meshik_far = meshikEdit(bar, {bent}, far, L);
  std::printf("Fig. 8 at 135 degrees: weights %.3f %.3f; stretch: learned %.4f, MeshIK %.4f; "
              "volume: learned %.4f, MeshIK %.4f\n",
              beyond.weights(0), beyond.weights(1), stretchOf(bar, beyond.positions),
              stretchOf(bar, meshik_far.positions),
              computeMetrics(bar, beyond.positions, Metric::LSD).volume_ratio,
              computeMetrics(bar, meshik_far.positions, Metric::LSD).volume_ratio);
  EXPECT_NEAR(computeMetrics(bar, beyond.positions, Metric::LSD).volume_ratio, 1.0, 0.005);

  // A 180 degree elbow bends the inside of the bar tighter than its half width: no flip-free
  // shape has that top face. Learning says so and keeps every tet; MeshIK inverts some.
  const Points folded = bendBar(bar.rest(), L, M_PI, true);
  const SolveResult refused = solve(learned_obj, topTo(bar, folded, L), bar.rest(), opt);
  EXPECT_EQ(refused.status, Status::Unreachable);
  EXPECT_EQ(invertedTets(bar, refused.positions), 0);
  const MeshIKResult meshik_folded = meshikEdit(bar, {bent}, folded, L);
  std::printf("Fig. 8 at 180 degrees: learning %s, MeshIK %d inverted tets\n",
              statusName(refused.status), meshik_folded.inverted);
  EXPECT_GT(meshik_folded.inverted, 0);
}

// Fig. 9: one example bent 90 degrees at an elbow and twisted 45; the handle follows the bend's
// motion only. The result bends like the example (its elbow, not the plain deformation's even
// arc) and keeps little of its twist. (With a 90 degree twist the twist's shear fights the
// handle: the example then gets weight 0.40 and the elbow is lost; docs/learning.md.)
TEST(LearningFigures, ExtractsTheBendFromABentAndTwistedExample) {
  const double L = 4.0;
  const TetMesh bar = makeBar(3, 3, 12, 1.0, 1.0, L);
  const Points bent = bendBar(bar.rest(), L, M_PI / 2, true);
  const Points example = bendBar(twistAboutVertical(bar.rest(), 45.0, L), L, M_PI / 2, true);
  const Constraints c = topTo(bar, bent, L);
  const SolveResult plain = solve(Objective(bar, Metric::LSD), c, bar.rest());
  const SolveResult learned =
      solve(learningObjective(bar, bar, {example}, true, Metric::LSD), c, bar.rest());
  ASSERT_EQ(plain.status, Status::Converged) << plain.message;
  ASSERT_EQ(learned.status, Status::Converged) << learned.message;
  EXPECT_EQ(invertedTets(bar, learned.positions), 0);
  const std::vector<int> low = verticesWhere(bar, 2, L / 4), mid = verticesWhere(bar, 2, L / 2);
  const double example_twist = turnDegrees(bent, example, mid);
  const double learned_twist = turnDegrees(bent, learned.positions, mid);
  auto offBend = [&](const Points& X) { return maxDistance(X, bent); };
  std::printf("Fig. 9: mid-bar twist: example %.1f, learned %.1f, plain %.1f degrees; turn at "
              "a quarter of the bar: elbow 0, learned %.1f, plain %.1f; off the elbow: learned "
              "%.3f, plain %.3f; weights %.3f %.3f\n",
              example_twist, learned_twist, turnDegrees(bent, plain.positions, mid),
              turnDegrees(bar.rest(), learned.positions, low),
              turnDegrees(bar.rest(), plain.positions, low), offBend(learned.positions),
              offBend(plain.positions), learned.weights(0), learned.weights(1));
  const MeshIKResult meshik = meshikEdit(bar, {example}, bent, L);
  std::printf("Fig. 9: stretch: learned %.4f, MeshIK %.4f (%d inverted, mid-bar twist %.1f), "
              "plain %.4f\n",
              stretchOf(bar, learned.positions), stretchOf(bar, meshik.positions), meshik.inverted,
              turnDegrees(bent, meshik.positions, mid), stretchOf(bar, plain.positions));
  // MeshIK blends the example's rotations, twist and all: its bend keeps the twist (the paper's
  // Fig. 9(b)). By Table 2's stretch it is 4% lower here (docs/learning.md).
  EXPECT_GT(turnDegrees(bent, meshik.positions, mid), 3 * learned_twist);
  EXPECT_NEAR(example_twist, 22.5, 0.5);
  EXPECT_LT(learned_twist, 0.25 * example_twist);
  EXPECT_LT(offBend(learned.positions), offBend(plain.positions));
  EXPECT_LT(turnDegrees(bar.rest(), learned.positions, low),
            0.7 * turnDegrees(bar.rest(), plain.positions, low));
  EXPECT_GT(learned.weights(1), 0.5);
}

// The bordered CG (one solve for positions and weights) and the Cholesky Schur complement
// reach the same learned edit.
TEST(LearningFigures, BorderedCgAgreesWithCholesky) {
  const double L = 4.0;
  const TetMesh bar = makeBar(3, 3, 12, 1.0, 1.0, L);
  const Points bent = bendBar(bar.rest(), L, M_PI / 2, true);
  const Objective obj = learningObjective(
      bar, bar, {bendBar(twistAboutVertical(bar.rest(), 45.0, L), L, M_PI / 2, true)}, true,
      Metric::LSD);
  SolverOptions cholesky, cg;
  cholesky.linear = LinearSolver::Cholesky;
  cg.linear = LinearSolver::CG;
  cg.cg_tolerance = 1e-8;
  const SolveResult a = solve(obj, topTo(bar, bent, L), bar.rest(), cholesky);
  const SolveResult b = solve(obj, topTo(bar, bent, L), bar.rest(), cg);
  ASSERT_EQ(a.status, Status::Converged) << a.message;
  ASSERT_EQ(b.status, Status::Converged) << b.message;
  EXPECT_EQ(b.linear_solver.substr(0, 2), "cg");
  EXPECT_EQ(invertedTets(bar, b.positions), 0);
  EXPECT_LT((a.weights - b.weights).norm(), 1e-5);
  EXPECT_LT(maxDistance(a.positions, b.positions), 1e-5);
}

// Fig. 10: two examples, the upper half twisted one way and the lower half the other; turning
// the top handle twists the upper part more than the lower, and past the example extrapolates.
TEST(LearningFigures, LearnsWhereTheTwistGoesAndExtrapolates) {
  const double L = 4.0;
  const TetMesh bar = makeBar(3, 3, 12, 1.0, 1.0, L);
  const double quarter = M_PI / 2;
  const Points upper = twistBar(bar.rest(), [&](double z) { return quarter * smoothstep(2 * z / L - 1); });
  const Points lower = twistBar(bar.rest(), [&](double z) { return -quarter * smoothstep(2 * z / L); });
  const Objective obj = learningObjective(bar, bar, {upper, lower}, true, Metric::LSD);
  const std::vector<int> mid = verticesWhere(bar, 2, L / 2), top = verticesWhere(bar, 2, L);
  const Vec3 centre(0.5, 0.5, L);
  for (const double degrees : {60.0, 135.0}) {
    const Constraints c =
        test::barConstraints(bar, test::rotationAbout(centre, Vec3::UnitZ(), degrees * M_PI / 180));
    const SolveResult learned = solve(obj, c, bar.rest());
    const SolveResult plain = solve(Objective(bar, Metric::LSD), c, bar.rest());
    ASSERT_EQ(learned.status, Status::Converged) << learned.message;
    ASSERT_EQ(plain.status, Status::Converged) << plain.message;
    EXPECT_EQ(invertedTets(bar, learned.positions), 0);
    const double lower_turn = turnDegrees(bar.rest(), learned.positions, mid);
    const double plain_lower = turnDegrees(bar.rest(), plain.positions, mid);
    Points turned = bar.rest();
    const Mat4 T = test::rotationAbout(centre, Vec3::UnitZ(), degrees * M_PI / 180);
    for (int v : top) turned.row(v) = (T.topLeftCorner<3, 3>() * bar.rest().row(v).transpose() +
                                       T.topRightCorner<3, 1>()).transpose();
    const MeshIKResult meshik = meshikEdit(bar, {upper, lower}, turned, L);
    std::printf("Fig. 10, top turned %.0f: lower half turns %.1f (plain %.1f, MeshIK %.1f), "
                "upper %.1f; weights %.3f %.3f %.3f; stretch: learned %.4f, MeshIK %.4f (%d "
                "inverted), plain %.4f\n",
                degrees, lower_turn, plain_lower, turnDegrees(bar.rest(), meshik.positions, mid),
                degrees - lower_turn, learned.weights(0), learned.weights(1), learned.weights(2),
                stretchOf(bar, learned.positions), stretchOf(bar, meshik.positions),
                meshik.inverted, stretchOf(bar, plain.positions));
    EXPECT_EQ(meshik.inverted, 0);
    EXPECT_LT(lower_turn, 0.25 * degrees);
    EXPECT_GT(plain_lower, 0.4 * degrees);
    if (degrees > 90.0) EXPECT_GT(learned.weights(1), 1.0);  // past the example
  }
}

// Issue 26: two volume-keeping examples (a bend, a twist) and the top pulled or pushed by 10% of
// the length with the add-on's volume term. The weights stay an affine blend (sum 1): scaling
// them would scale every tet's target, and the body's volume with it (1.22 and 0.80 in the
// add-on before), where the plain solve keeps it.
TEST(LearningFigures, KeepsTheVolumeWhenTheExamplesDo) {
  const double L = 4.0;
  const TetMesh bar = makeBar(3, 3, 12, 1.0, 1.0, L);
  const std::vector<Points> examples = {bendBar(bar.rest(), L, M_PI / 2),
                                        twistAboutVertical(bar.rest(), 45.0, L)};
  for (const Points& X : examples)
    EXPECT_NEAR(computeMetrics(bar, X, Metric::LSD).volume_ratio, 1.0, 0.01);
  const Objective learned_obj =
      learningObjective(bar, bar, examples, true, Metric::LSD, kDefaultVolumeStiffness);
  const Objective plain_obj(bar, Metric::LSD, kDefaultVolumeStiffness);
  for (const double pull : {0.1 * L, -0.1 * L}) {
    Mat4 T = Mat4::Identity();
    T(2, 3) = pull;
    const Constraints c = test::barConstraints(bar, T);
    const SolveResult learned = solve(learned_obj, c, bar.rest());
    const SolveResult plain = solve(plain_obj, c, bar.rest());
    ASSERT_EQ(learned.status, Status::Converged) << learned.message;
    ASSERT_EQ(plain.status, Status::Converged) << plain.message;
    EXPECT_EQ(invertedTets(bar, learned.positions), 0);
    const double volume = computeMetrics(bar, learned.positions, Metric::LSD).volume_ratio;
    const double plain_volume = computeMetrics(bar, plain.positions, Metric::LSD).volume_ratio;
    std::printf("top moved %+.1f: volume learned %.4f, plain %.4f; weights %.3f %.3f %.3f\n",
                pull, volume, plain_volume, learned.weights(0), learned.weights(1),
                learned.weights(2));
    EXPECT_NEAR(volume, 1.0, 0.02);
    EXPECT_NEAR(volume, plain_volume, 0.005);
    EXPECT_NEAR(learned.weights.sum(), 1.0, 1e-9);
  }
}

}  // namespace
}  // namespace tetdeform
