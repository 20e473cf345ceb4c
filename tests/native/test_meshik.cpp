// MeshIK (Sumner et al. 2005) on tets, the baseline of the paper's deformation learning: the
// exponential map's derivative and the Gauss-Newton Jacobian against finite differences, one
// bent example reproduced, linear = nonlinear on pure stretches, weights of a part-way edit, the
// log's branch kept across a twist through 180 degrees, and the input errors.
#include <gtest/gtest.h>

#include <cstdio>
#include <random>

#include "../../native/src/matrix3.h"
#include "bar_edits.h"
#include "tetdeform/meshik.h"
#include "tetdeform/metrics.h"
#include "tetdeform/transfer.h"
#include "test_util.h"

using namespace tetdeform;

namespace {

constexpr double kLength = 4.0;

const TetMesh& testBar() {
  static const TetMesh bar = makeBar(3, 3, 12, 1.0, 1.0, kLength, 6);
  return bar;
}

std::vector<int> bottom() { return verticesWhere(testBar(), 2, 0.0); }
std::vector<int> top() { return verticesWhere(testBar(), 2, kLength); }

// Bottom and top together: the anchors and the handle of every edit here.
std::vector<int> bottomAndTop() {
  std::vector<int> v = bottom(), t = top();
  v.insert(v.end(), t.begin(), t.end());
  return v;
}

Points rowsOf(const Points& X, const std::vector<int>& vertices) {
  Points P(vertices.size(), 3);
  for (size_t k = 0; k < vertices.size(); ++k) P.row(k) = X.row(vertices[k]);
  return P;
}

// The top face bent by `angle` in the y-z plane along an arc of the bar's length (the paper's
// Fig. 3 bend at pi / 2), solved by the project's LSD solver: a flip-free example pose.
Points bentBar(double angle) {
  const double r = kLength / angle;
  const Eigen::Affine3d bend = Eigen::Translation3d(0.5, 0.5 + r * (1 - std::cos(angle)),
                                                    r * std::sin(angle)) *
                               Eigen::AngleAxisd(-angle, Vec3::UnitX()) *
                               Eigen::Translation3d(-0.5, -0.5, -kLength);
  const SolveResult s = solve(Objective(testBar(), Metric::LSD),
                              test::barConstraints(testBar(), bend.matrix()), testBar().rest());
  EXPECT_EQ(s.status, Status::Converged) << s.message;
  EXPECT_EQ(computeMetrics(testBar(), s.positions, Metric::LSD).inverted, 0);
  return s.positions;
}

const Points& bent90() {
  static const Points X = bentBar(M_PI / 2);
  return X;
}

double maxVertexError(const Points& A, const Points& B) {
  return (A - B).rowwise().norm().maxCoeff();
}

}  // namespace

TEST(MeshIK, ExpRotationAndItsDerivativeMatchFiniteDifferences) {
  std::mt19937 rng(3);
  std::normal_distribution<double> n;
  const double h = 1e-6;
  // Small (the series branch), ordinary, and near and past pi.
  for (double length : {1e-5, 5e-3, 0.7, 2.5, 3.1, 3.3, 5.0}) {
    for (int trial = 0; trial < 3; ++trial) {
      const Vec3 v = length * Vec3(n(rng), n(rng), n(rng)).normalized();
      const Vec3 dv(n(rng), n(rng), n(rng));
      const Mat3 expected = Eigen::AngleAxisd(v.norm(), v.normalized()).toRotationMatrix();
      EXPECT_LE((expRotation(v) - expected).norm(), 1e-14);
      const Mat3 fd = (expRotation(v + h * dv) - expRotation(v - h * dv)) / (2 * h);
      EXPECT_LE((expRotationDerivative(v, dv) - fd).norm(), 1e-8 * dv.norm())
          << "|v| = " << length;
    }
  }
}

TEST(MeshIK, FeatureDerivativesAndEnergyGradientMatchFiniteDifferences) {
  const TetMesh& bar = testBar();
  const std::vector<Points> examples = {bent90(), twistAboutVertical(bar.rest(), 120, kLength)};
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-0.05, 0.05);
  Points Y = bar.rest();
  for (int v = 0; v < Y.rows(); ++v) Y.row(v) += Vec3(u(rng), u(rng), u(rng)).transpose();
  const Eigen::Vector3d w(0.3, 0.5, 0.4);
  const double h = 1e-6;
  for (bool linear : {false, true}) {
    SCOPED_TRACE(linear ? "linear" : "nonlinear");
    MeshIKOptions opt;
    opt.linear = linear;
    const MeshIK ik(bar, examples, bottom(), opt);
    ASSERT_EQ(ik.numWeights(), 3);
    for (int e : {0, 101, bar.numTets() - 1}) {
      std::vector<Mat3> dT(3);
      ik.feature(e, w, dT.data());
      for (int i = 0; i < 3; ++i) {
        const Eigen::Vector3d dw = h * Eigen::Vector3d::Unit(i);
        const Mat3 fd = (ik.feature(e, w + dw) - ik.feature(e, w - dw)) / (2 * h);
        EXPECT_LE((dT[i] - fd).norm(), 1e-7 * (1 + fd.norm())) << "tet " << e << " weight " << i;
      }
    }
    Points gy;
    Eigen::VectorXd gw;
    ik.energy(Y, w, &gy, &gw);
    for (int i = 0; i < 3; ++i) {
      const Eigen::Vector3d dw = h * Eigen::Vector3d::Unit(i);
      const double fd = (ik.energy(Y, w + dw) - ik.energy(Y, w - dw)) / (2 * h);
      EXPECT_NEAR(gw(i), fd, 1e-7 * (1 + std::abs(fd))) << "weight " << i;
    }
    for (int v : {0, 17, static_cast<int>(Y.rows()) - 1})
      for (int k = 0; k < 3; ++k) {
        Points Yp = Y, Ym = Y;
        Yp(v, k) += h;
        Ym(v, k) -= h;
        const double fd = (ik.energy(Yp, w) - ik.energy(Ym, w)) / (2 * h);
        EXPECT_NEAR(gy(v, k), fd, 1e-7 * (1 + std::abs(fd))) << "vertex " << v << " axis " << k;
      }
  }
}

TEST(MeshIK, ReproducesOneBentExampleFromItsHandle) {
  const TetMesh& bar = testBar();
  const std::vector<int> fixed = bottomAndTop();
  for (bool include_rest : {true, false}) {
    SCOPED_TRACE(include_rest ? "with the rest pose" : "example alone");
    MeshIKOptions opt;
    opt.include_rest = include_rest;
    const MeshIKResult r = meshik(bar, {bent90()}, fixed, rowsOf(bent90(), fixed), opt);
    EXPECT_EQ(r.status, Status::Converged) << r.message;
    EXPECT_EQ(r.inverted, 0);
    EXPECT_LE(maxVertexError(r.positions, bent90()), 1e-6);
    EXPECT_LE(r.energy, 1e-12);
    ASSERT_EQ(r.weights.size(), include_rest ? 2u : 1u);
    EXPECT_NEAR(r.weights.back(), 1.0, 1e-6);
    if (include_rest) EXPECT_NEAR(r.weights.front(), 0.0, 1e-6);
    std::printf("bend 90 reproduced (%s): %d iterations, vertex error %.2e\n",
                include_rest ? "rest + example" : "example", r.iterations,
                maxVertexError(r.positions, bent90()));
  }
}

TEST(MeshIK, LinearAndNonlinearAgreeOnPureStretches) {
  // Stretches have R = I, so exp(sum w log R) = I and both feature spaces are sum w S.
  const TetMesh& bar = testBar();
  Points tall = bar.rest(), thin = bar.rest();
  tall.col(2) *= 1.3;
  thin.col(0) *= 0.8;
  thin.col(1) *= 0.9;
  const std::vector<int> fixed = bottomAndTop();
  Points targets = rowsOf(bar.rest(), fixed);
  for (Eigen::Index k = 0; k < targets.rows(); ++k)
    if (targets(k, 2) > 0.0) targets(k, 2) = 1.15 * kLength;
  MeshIKOptions linear;
  linear.linear = true;
  const MeshIKResult a = meshik(bar, {tall, thin}, fixed, targets);
  const MeshIKResult b = meshik(bar, {tall, thin}, fixed, targets, linear);
  EXPECT_EQ(a.status, Status::Converged) << a.message;
  EXPECT_EQ(b.status, Status::Converged) << b.message;
  EXPECT_EQ(b.iterations, 1);
  EXPECT_EQ(a.inverted, 0);
  EXPECT_EQ(b.inverted, 0);
  EXPECT_LE(maxVertexError(a.positions, b.positions), 1e-8);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(a.weights[i], b.weights[i], 1e-8);
  EXPECT_NEAR(a.energy, b.energy, 1e-12);
  // Half the example's stretch along z: the tall example at about half weight.
  EXPECT_NEAR(a.weights[1], 0.5, 0.1);
}

TEST(MeshIK, HandleMovedPartWayGivesWeightsBetweenZeroAndOne) {
  const TetMesh& bar = testBar();
  const std::vector<int> fixed = bottomAndTop();
  const Points half = bentBar(M_PI / 4);
  const MeshIKResult r = meshik(bar, {bent90()}, fixed, rowsOf(half, fixed));
  EXPECT_EQ(r.status, Status::Converged) << r.message;
  EXPECT_EQ(r.inverted, 0);
  ASSERT_EQ(r.weights.size(), 2u);
  for (double w : r.weights) {
    EXPECT_GT(w, 0.2);
    EXPECT_LT(w, 0.8);
  }
  // The blend follows the examples' shape: close to the LSD bend of 45 degrees.
  EXPECT_LE(maxVertexError(r.positions, half), 0.1);
  std::printf("bend 45 from a 90 example: weights %.3f %.3f, %d iterations, vs LSD %.3f\n",
              r.weights[0], r.weights[1], r.iterations, maxVertexError(r.positions, half));
}

TEST(MeshIK, LogBranchFollowsATwistThrough180Degrees) {
  const TetMesh& bar = testBar();
  const double degrees = 220.0;
  const Points twisted = twistAboutVertical(bar.rest(), degrees, kLength);
  const std::vector<Mat3> G = deformationGradients(bar, twisted);
  std::vector<Mat3> R(G.size());
  for (size_t e = 0; e < G.size(); ++e) {
    Mat3 S;
    polar(G[e], R[e], S);
  }
  const std::vector<Vec3> logs = rotationLogs(bar, R);
  // The twist turns a tet at height z by degrees * z / length about +z (its shear adds a small
  // turn about a horizontal axis): every log on that branch, none flipped to the other side.
  double worst = 0.0, highest = 0.0;
  for (int e = 0; e < bar.numTets(); ++e) {
    double z = 0.0;
    for (int c = 0; c < 4; ++c) z += bar.rest()(bar.tets()(e, c), 2) / 4;
    const double turn = degrees * M_PI / 180.0 * z / kLength;
    worst = std::max(worst, std::abs(logs[e].z() - turn));
    highest = std::max(highest, logs[e].norm());
  }
  EXPECT_LE(worst, 0.3);
  EXPECT_GT(highest, M_PI + 0.5);

  // Half of the twist in the blend: the top turns by about half of its angle, the same way.
  const std::vector<int> fixed = bottom();
  const MeshIK ik(bar, {twisted}, fixed);
  for (int e = 0; e < bar.numTets(); ++e) {
    Mat3 Rh, Sh;
    polar(ik.feature(e, Eigen::Vector2d(0.5, 0.5)), Rh, Sh);
    const Eigen::AngleAxisd aa(Rh);
    EXPECT_NEAR(aa.angle() * aa.axis().z(), 0.5 * logs[e].z(), 0.2) << "tet " << e;
  }
  // And the example is reproduced from its top, Gauss-Newton started half way: from T = I it
  // turns the top the short way round, -140 degrees, into a local minimum (start_weights).
  const std::vector<int> handles = bottomAndTop();
  MeshIKOptions half_way;
  half_way.start_weights = {0.5, 0.5};
  const MeshIKResult r = meshik(bar, {twisted}, handles, rowsOf(twisted, handles), half_way);
  EXPECT_EQ(r.status, Status::Converged) << r.message;
  EXPECT_EQ(r.inverted, 0);
  EXPECT_LE(maxVertexError(r.positions, twisted), 1e-6);
  EXPECT_NEAR(r.weights[1], 1.0, 1e-6);
}

TEST(MeshIK, RejectsBadInput) {
  const TetMesh& bar = testBar();
  const std::vector<int> fixed = bottom();
  EXPECT_THROW(MeshIK(bar, {bent90()}, {}), std::invalid_argument);
  EXPECT_THROW(MeshIK(bar, {bent90()}, {0, 0}), std::invalid_argument);
  EXPECT_THROW(MeshIK(bar, {bent90()}, {bar.numVertices()}), std::invalid_argument);
  EXPECT_THROW(MeshIK(bar, {Points(bar.rest().topRows(5))}, fixed), std::invalid_argument);
  Points flat = bar.rest();
  flat.col(0).setZero();
  EXPECT_THROW(MeshIK(bar, {flat}, fixed), std::invalid_argument);
  MeshIKOptions no_rest;
  no_rest.include_rest = false;
  EXPECT_THROW(MeshIK(bar, {}, fixed, no_rest), std::invalid_argument);
  MeshIKOptions three_weights;
  three_weights.start_weights = {0.0, 0.5, 0.5};
  EXPECT_THROW(MeshIK(bar, {bent90()}, fixed, three_weights), std::invalid_argument);
  const MeshIKResult r = MeshIK(bar, {bent90()}, fixed).solve(Points::Zero(2, 3));
  EXPECT_EQ(r.status, Status::InvalidInput);
  EXPECT_FALSE(r.message.empty());
}
