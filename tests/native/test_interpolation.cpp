// Interpolation (Eq. 6) and the chain morph: terms, null modes, and bars twisted by 180, 360 and
// 720 degrees (mesh binds of analytically twisted surfaces) morphing through t * angle
// uniformly; a bend + twist pair; K = 3 blends. Every sample is checked for inverted tets.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "bar_edits.h"
#include "tetdeform/compatible.h"
#include "tetdeform/interpolation.h"
#include "tetdeform/metrics.h"

using namespace tetdeform;

namespace {

// A slender bar: the LSD blend of twists is uniform to 1% up to ~60 degrees per unit length
// (at 90 degrees per unit, 360 on a 1 x 1 x 4 bar, the middle sample leads by 1.25%).
constexpr double kLength = 12.0;

const TetMesh& morphBar() {
  static const TetMesh bar = makeBar(3, 3, 36, 1.0, 1.0, kLength, 6);
  return bar;
}

// The bar's mesh bind to its surface twisted by `degrees` about the axis.
Points twistedState(const TetMesh& bar, double degrees, double length) {
  const std::vector<int> surface = boxSurfaceVertices(bar);
  Points targets(surface.size(), 3);
  for (size_t i = 0; i < surface.size(); ++i) targets.row(i) = bar.rest().row(surface[i]);
  const CompatibleResult r =
      compatibleState(bar, surface, twistAboutVertical(targets, degrees, length));
  EXPECT_TRUE(r.ok) << r.message;
  return r.positions;
}

std::vector<double> steps(double last, double h) {
  std::vector<double> s;
  for (int i = 0; i * h <= last + 1e-12; ++i) s.push_back(i * h);
  return s;
}

double volume(const TetMesh& mesh, const Points& X) {
  return computeMetrics(mesh, X, Metric::LSD).volume_ratio * mesh.totalRestVolume();
}

// Mean turn (radians) of the vertices of `face` about its centroid from rest to X, each
// unwrapped against `previous` (the same quantity at the sample before).
double faceTurn(const TetMesh& mesh, const Points& X, const std::vector<int>& face,
                double previous) {
  Vec3 c = Vec3::Zero(), c0 = Vec3::Zero();
  for (int v : face) c += X.row(v).transpose(), c0 += mesh.rest().row(v).transpose();
  c /= face.size();
  c0 /= face.size();
  double sum = 0.0;
  for (int v : face) {
    const double a = std::atan2(X(v, 1) - c.y(), X(v, 0) - c.x()) -
                     std::atan2(mesh.rest()(v, 1) - c0.y(), mesh.rest()(v, 0) - c0.x());
    sum += a + 2.0 * M_PI * std::round((previous - a) / (2.0 * M_PI));
  }
  return sum / face.size();
}

void expectFlipFree(const TetMesh& mesh, const MorphResult& m) {
  for (size_t i = 0; i < m.positions.size(); ++i)
    EXPECT_EQ(computeMetrics(mesh, m.positions[i], Metric::LSD).inverted, 0) << "sample " << i;
}

}  // namespace

TEST(Interpolation, TermsAreOnePerTetAndStateWithNormalisedWeights) {
  const TetMesh& bar = morphBar();
  const Points X1 = bar.rest() * 2.0;
  const std::vector<Term> terms = interpolationTerms(bar, {bar.rest(), X1}, {3.0, 1.0});
  ASSERT_EQ(terms.size(), 2u * bar.numTets());
  double sum0 = 0.0, sum1 = 0.0;
  for (size_t k = 0; k < terms.size(); ++k)
    (k < size_t(bar.numTets()) ? sum0 : sum1) += terms[k].weight;
  EXPECT_NEAR(sum0, 0.75, 1e-12);
  EXPECT_NEAR(sum1, 0.25, 1e-12);
  EXPECT_TRUE(terms[bar.numTets()].B.isApprox(0.5 * bar.restInverse(0)));
  EXPECT_THROW(interpolationTerms(bar, {bar.rest(), -X1}, {1.0, 1.0}), std::invalid_argument);
  EXPECT_THROW(interpolationTerms(bar, {bar.rest(), X1}, {0.0, 0.0}), std::invalid_argument);
  EXPECT_THROW(morphSequence(bar, {bar.rest(), X1}, {0.5, 0.2}, {}), std::invalid_argument);
  EXPECT_THROW(morphSequence(bar, {bar.rest(), X1}, {0.5, 1.5}, {}), std::invalid_argument);
  EXPECT_THROW(interpolate(bar, {bar.rest(), X1}, {1, 1}, bar.rest(), {0, 1}),
               std::invalid_argument);  // two anchors leave a rotation free
}

TEST(Interpolation, RigidPinsRemoveRigidMotions) {
  // The six pinned coordinates read a full-rank 6x6 map of the rigid motions.
  const Points& X = morphBar().rest();
  const std::vector<CoordinatePin> pins = rigidPins(X);
  ASSERT_EQ(pins.size(), 6u);
  Eigen::Matrix<double, 6, 6> M;
  for (int i = 0; i < 6; ++i) {
    const Vec3 x = X.row(pins[i].vertex).transpose();
    for (int j = 0; j < 3; ++j) {
      M(i, j) = pins[i].axis == j;
      M(i, 3 + j) = Vec3::Unit(j).cross(x)(pins[i].axis);
    }
  }
  EXPECT_GT(std::abs(M.determinant()), 1e-3);
}

TEST(Interpolation, AlignRigidlyUndoesARigidMotion) {
  const TetMesh& bar = morphBar();
  const Mat4 T = test::rotationAbout(Vec3(1, 2, 3), Vec3(1, 1, 0), 2.0);
  Points X = (bar.rest() * T.topLeftCorner<3, 3>().transpose()).rowwise() +
             T.topRightCorner<3, 1>().transpose();
  alignRigidly(X, {bar.rest()}, {1.0}, vertexVolumes(bar));
  EXPECT_LT((X - bar.rest()).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(Interpolation, BlendOfAStateWithItselfIsThatStateWhereverItStarts) {
  const TetMesh& bar = morphBar();
  const Points M1 = twistedState(bar, 90, kLength);
  // Unanchored: from rest, the result is M1 placed where M1 is (aligned to the blend).
  const SolveResult r = interpolate(bar, {M1, M1}, {0.3, 0.7}, bar.rest(), {});
  EXPECT_EQ(r.status, Status::Converged) << r.message;
  EXPECT_LT((r.positions - M1).cwiseAbs().maxCoeff(), 1e-4);
}

class TwistMorph : public ::testing::TestWithParam<std::tuple<double, bool>> {};

TEST_P(TwistMorph, TurnsUniformly) {
  const auto [degrees, anchored] = GetParam();
  const TetMesh& bar = morphBar();
  const std::vector<Points> states{bar.rest(), twistedState(bar, degrees, kLength)};
  const std::vector<double> samples = steps(1.0, 0.05);
  const std::vector<int> top = verticesWhere(bar, 2, kLength), bottom = verticesWhere(bar, 2, 0.0);
  const MorphResult m = morphSequence(bar, states, samples, anchored ? bottom : std::vector<int>{});
  ASSERT_EQ(m.status, Status::Converged) << m.message;
  ASSERT_EQ(m.positions.size(), samples.size());
  expectFlipFree(bar, m);
  EXPECT_TRUE(m.positions.front() == states[0]);
  EXPECT_TRUE(m.positions.back() == states[1]);
  const double v0 = volume(bar, states[0]), v1 = volume(bar, states[1]);
  const double tol = std::max(0.01 * degrees, 2.0);
  double turn_top = 0.0, turn_bottom = 0.0, worst = 0.0, worst_volume = 0.0;
  int iterations = 0;
  for (size_t i = 0; i < samples.size(); ++i) {
    const Points& X = m.positions[i];
    const double t = samples[i];
    turn_top = faceTurn(bar, X, top, turn_top);
    turn_bottom = faceTurn(bar, X, bottom, turn_bottom);
    const double twist = (turn_top - turn_bottom) * 180.0 / M_PI;
    EXPECT_NEAR(twist, t * degrees, tol) << "sample " << i;
    const double blend = (1 - t) * v0 + t * v1;
    EXPECT_NEAR(volume(bar, X), blend, 0.02 * blend) << "sample " << i;
    worst = std::max(worst, std::abs(twist - t * degrees));
    worst_volume = std::max(worst_volume, std::abs(volume(bar, X) - blend) / blend);
    iterations = std::max(iterations, m.samples[i].iterations);
  }
  std::printf("twist %3.0f %s: worst twist error %.2f deg, volume %.2f%%, max %d iterations, "
              "%.2f s\n",
              degrees, anchored ? "anchored  " : "unanchored", worst, 100 * worst_volume,
              iterations, m.total_seconds);
}

INSTANTIATE_TEST_SUITE_P(Degrees, TwistMorph,
                         ::testing::Combine(::testing::Values(180.0, 360.0, 720.0),
                                            ::testing::Bool()));

TEST(Interpolation, BendAndTwistPairIsFlipFreeAndAnchoredEndsStay) {
  // The paper's Fig. 6(a): a bar and its bent + twisted state, the bottom fixed.
  const TetMesh bar = makeBar(4, 4, 16, 1.0, 1.0, 4.0, 6);
  const Eigen::Affine3d twist = Eigen::Translation3d(0.5, 0.5, 4.0) *
                                Eigen::AngleAxisd(M_PI / 2, Vec3::UnitZ()) *
                                Eigen::Translation3d(-0.5, -0.5, -4.0);
  const Mat4 edit = test::barEdits()[2].transform * twist.matrix();
  const SolveResult bent = solve(Objective(bar, Metric::LSD), test::barConstraints(bar, edit),
                                 bar.rest());
  ASSERT_EQ(bent.status, Status::Converged);
  const std::vector<int> bottom = verticesWhere(bar, 2, 0.0);
  const MorphResult m = morphSequence(bar, {bar.rest(), bent.positions}, steps(1.0, 0.1), bottom);
  ASSERT_EQ(m.status, Status::Converged) << m.message;
  expectFlipFree(bar, m);
  // The top face centre moves monotonically away from where it starts.
  const std::vector<int> top = verticesWhere(bar, 2, 4.0);
  double last = -1.0;
  for (const Points& X : m.positions) {
    Vec3 c = Vec3::Zero();
    for (int v : top) c += (X.row(v) - bar.rest().row(v)).transpose();
    const double moved = c.norm() / top.size();
    EXPECT_GT(moved, last);
    last = moved;
    for (int v : bottom) EXPECT_LT((X.row(v) - bar.rest().row(v)).norm(), 1e-9);
  }
}

TEST(Interpolation, ThreeStatesBlendAndChain) {
  // K = 3: rest, twisted +90 and -90; the equal blend of the two twists is untwisted, and the
  // chain 0 -> 1 -> 2 passes through rest-like shapes flip-free.
  const TetMesh& bar = morphBar();
  const std::vector<Points> states{bar.rest(), twistedState(bar, 90, kLength),
                                   twistedState(bar, -90, kLength)};
  const std::vector<int> bottom = verticesWhere(bar, 2, 0.0), top = verticesWhere(bar, 2, kLength);
  const SolveResult r = interpolate(bar, states, {0.0, 0.5, 0.5}, states[1], bottom);
  ASSERT_EQ(r.status, Status::Converged) << r.message;
  EXPECT_EQ(computeMetrics(bar, r.positions, Metric::LSD).inverted, 0);
  EXPECT_NEAR(faceTurn(bar, r.positions, top, 0.0) * 180 / M_PI, 0.0, 1.0);
  // A third of each: near the rest (weights 1/3 each, the twists cancel).
  const SolveResult third = interpolate(bar, states, {1, 1, 1}, bar.rest(), {});
  ASSERT_EQ(third.status, Status::Converged) << third.message;
  EXPECT_NEAR(faceTurn(bar, third.positions, top, 0.0) -
                  faceTurn(bar, third.positions, bottom, 0.0),
              0.0, 1.0 * M_PI / 180);
  const MorphResult m = morphSequence(bar, states, steps(2.0, 0.25), {});
  ASSERT_EQ(m.status, Status::Converged) << m.message;
  expectFlipFree(bar, m);
  EXPECT_TRUE(m.positions[4] == states[1]);
  EXPECT_TRUE(m.positions[8] == states[2]);
}

TEST(Interpolation, UnanchoredFullTurnHasNoPopAndItsCrossfadeIsRefined) {
  // Issue 18: the unanchored 360 degree twist at 9 samples turned by 179.8 degrees in its last
  // step (median 4.0). Each step's best rigid fit (Kabsch over all vertices, volume weights)
  // must stay within 1.5 times the median step + 5 degrees, and t = 1 be the state exactly.
  const TetMesh& bar = morphBar();
  const std::vector<Points> states{bar.rest(), twistedState(bar, 360, kLength)};
  const std::vector<double> samples = steps(1.0, 0.125);
  const MorphResult m = morphSequence(bar, states, samples, {});
  ASSERT_EQ(m.status, Status::Converged) << m.message;
  ASSERT_EQ(m.positions.size(), samples.size());
  expectFlipFree(bar, m);
  EXPECT_TRUE(m.positions.back() == states[1]);
  const std::vector<double> w = vertexVolumes(bar);
  std::vector<double> angles;
  for (size_t i = 0; i + 1 < m.positions.size(); ++i) {
    const Mat3 R = rigidFit(m.positions[i], m.positions[i + 1], w).topLeftCorner<3, 3>();
    angles.push_back(std::acos(std::clamp((R.trace() - 1.0) / 2.0, -1.0, 1.0)) * 180.0 / M_PI);
  }
  std::vector<double> sorted = angles;
  std::sort(sorted.begin(), sorted.end());
  const size_t n = sorted.size();
  const double median = n % 2 ? sorted[n / 2] : 0.5 * (sorted[n / 2 - 1] + sorted[n / 2]);
  for (size_t i = 0; i < angles.size(); ++i)
    EXPECT_LE(angles[i], 1.5 * median + 5.0) << "step " << i << ", median " << median;
  // The crossfade refinement from the same 9 samples: met, the asked samples kept, more added.
  InterpolationOptions opt;
  opt.crossfade_tolerance = 0.01;
  const MorphResult r = morphSequence(bar, states, samples, {}, opt);
  ASSERT_EQ(r.status, Status::Converged) << r.message;
  expectFlipFree(bar, r);
  EXPECT_TRUE(r.crossfade_met);
  EXPECT_TRUE(r.crossfade.within(opt.crossfade_tolerance));
  EXPECT_GT(r.values.size(), samples.size());
  for (size_t i = 1; i < r.values.size(); ++i) EXPECT_GT(r.values[i], r.values[i - 1]);
  for (double s : samples)
    EXPECT_NE(std::find(r.values.begin(), r.values.end(), s), r.values.end()) << s;
  std::printf("360 unanchored, 9 samples: worst Kabsch step %.2f deg (median %.2f); refined to "
              "%zu samples, crossfade tet %.4f volume %.4f\n",
              *std::max_element(angles.begin(), angles.end()), median, r.values.size(),
              r.crossfade.tet, r.crossfade.volume);
}

TEST(Interpolation, ProgressCancelsAndKeepsTheSamplesBefore) {
  const TetMesh& bar = morphBar();
  const std::vector<Points> states{bar.rest(), twistedState(bar, 90, kLength)};
  const MorphResult m = morphSequence(bar, states, steps(1.0, 0.25), {}, {},
                                      [](int i, int) { return i < 2; });
  EXPECT_EQ(m.status, Status::Cancelled);
  EXPECT_EQ(m.positions.size(), 2u);
}
