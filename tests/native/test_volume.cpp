// The volume term kappa (log det J)^2 on the paper's bar edits: volume kept under axial load too,
// flip-free, handles met, and the reported energy is the one minimised.
#include <gtest/gtest.h>

#include <cstdio>

#include "bar_edits.h"
#include "tetdeform/metrics.h"
#include "tetdeform/solver.h"

using namespace tetdeform;

namespace {

const TetMesh& testBar() {
  static const TetMesh bar = makeBar(4, 4, 16, 1.0, 1.0, 4.0, 6);
  return bar;
}

}  // namespace

TEST(Volume, DefaultStiffnessKeepsVolumeOnEveryBarEdit) {
  // Goals: elongate and squash 37.5% within 3% of the rest volume, bends and twists within 1%.
  // Measured at kappa = 10: 1.018, 0.980, 1.0004, 0.9999, 0.9994.
  const TetMesh& bar = testBar();
  const double tolerance[] = {0.03, 0.03, 0.01, 0.01, 0.01};
  const std::vector<test::BarEdit> edits = test::barEdits();
  for (Metric m : {Metric::LSD, Metric::IMR}) {
    const Objective obj(bar, m, kDefaultVolumeStiffness);
    for (size_t e = 0; e < edits.size(); ++e) {
      const test::BarEdit& edit = edits[e];
      SCOPED_TRACE(std::string(metricName(m)) + " " + edit.name);
      const SolveResult r = solve(obj, test::barConstraints(bar, edit.transform), bar.rest());
      const ResultMetrics q = computeMetrics(bar, r.positions, m, kDefaultVolumeStiffness);
      EXPECT_EQ(r.status, Status::Converged) << r.message;
      EXPECT_EQ(q.inverted, 0);
      EXPECT_LE(r.handle_error, 1e-6 * 4.0);
      EXPECT_NEAR(q.volume_ratio, 1.0, tolerance[e]);
      // The metrics report the energy the solver minimised.
      EXPECT_NEAR(q.energy, r.energy, 1e-12 * r.energy);
      for (size_t i = 1; i < r.energy_history.size(); ++i)
        if (r.targets_reached[i])
          EXPECT_LE(r.energy_history[i], r.energy_history[i - 1] * (1 + 1e-14));
      std::printf("%s kappa %g %-9s iterations %3d volume %.4f stretch %.4f\n", metricName(m),
                  kDefaultVolumeStiffness, edit.name.c_str(), r.iterations, q.volume_ratio,
                  q.stretch);
    }
  }
}

TEST(Volume, StifferTermKeepsMoreVolume) {
  // The elongated bar's volume error falls monotonically with kappa (0.86, 0.13, 0.018 at 0, 1,
  // 10).
  const TetMesh& bar = testBar();
  const Constraints c = test::barConstraints(bar, test::barEdits()[0].transform);
  double previous = 1e9;
  for (double kappa : {0.0, 1.0, 10.0}) {
    const SolveResult r = solve(Objective(bar, Metric::LSD, kappa), c, bar.rest());
    const double error = std::abs(computeMetrics(bar, r.positions, Metric::LSD).volume_ratio - 1.0);
    EXPECT_LT(error, previous) << "kappa " << kappa;
    previous = error;
  }
}

TEST(Volume, ObjectiveRefusesBadStiffness) {
  const TetMesh& bar = testBar();
  EXPECT_THROW(Objective(bar, Metric::LSD, -1.0), std::invalid_argument);
  EXPECT_THROW(Objective(bar, Metric::LSD, std::nan("")), std::invalid_argument);
  // ARAP and STRETCH become barriers with the term, but the solver's flip bound keys on the metric.
  EXPECT_THROW(Objective(bar, Metric::ARAP, 1.0), std::invalid_argument);
  EXPECT_NO_THROW(Objective(bar, Metric::ARAP, 0.0));
  EXPECT_EQ(Objective(bar, Metric::IMR, 2.5).volumeStiffness(), 2.5);
}
