// Surface check + TetGen: raw triangle soups (mostly rejected by the check) and closed shapes
// bent towards the cases TetGen is fragile on: vertices pushed almost onto each other or through
// the surface, huge and tiny scales, far offsets, and tight quality and volume bounds. Errors are
// std::invalid_argument (bad surface or option) or std::runtime_error (TetGen failed); anything
// else escaping, a crash or a hang is a finding. The result is held to its promise: the input
// vertices first and unmoved, every index in range.
#include <cstdio>
#include <cstdlib>
#include <stdexcept>

#include "fuzz_input.h"
#include "meshing_shapes.h"
#include "tetdeform/surface_check.h"
#include "tetdeform/tetrahedralize.h"

using namespace tetdeform;

namespace {

shapes::Surface bentShape(FuzzedDataProvider& d) {
  shapes::Surface s;
  switch (d.ConsumeIntegralInRange<int>(0, 3)) {
    case 0: s = shapes::cube(); break;
    case 1: s = shapes::icosphere(0); break;
    case 2: s = shapes::icosphere(1); break;
    default: s = shapes::torus(1.0, 0.3, 6, 4); break;
  }
  const double scale = fuzz::magnitude(d);
  const Vec3 offset = Vec3::Constant(fuzz::magnitude(d) * (d.ConsumeBool() ? 0 : 1));
  const int n = static_cast<int>(s.V.rows());
  for (int edits = d.ConsumeIntegralInRange<int>(0, 8); edits > 0; --edits) {
    const int i = d.ConsumeIntegralInRange<int>(0, n - 1);
    const int j = d.ConsumeIntegralInRange<int>(0, n - 1);
    static constexpr double kTowards[] = {0.5, 0.9, 0.999, 1 - 1e-6, 1 - 1e-10, 1 - 1e-14, 1.5};
    switch (d.ConsumeIntegralInRange<int>(0, 2)) {
      case 0:  // towards (or past) another vertex
        s.V.row(i) += d.PickValueInArray(kTowards) * (s.V.row(j) - s.V.row(i));
        break;
      case 1:  // a small random push
        for (int k = 0; k < 3; ++k)
          s.V(i, k) += std::ldexp(d.ConsumeFloatingPointInRange<double>(-1, 1),
                                  -d.ConsumeIntegralInRange<int>(0, 52));
        break;
      default:  // towards the centre, through the surface
        s.V.row(i) *= 1 - d.PickValueInArray(kTowards);
        break;
    }
  }
  s.V = ((s.V * scale).rowwise() + offset.transpose()).eval();
  return s;
}

TetrahedralizeOptions options(FuzzedDataProvider& d) {
  static constexpr double kQuality[] = {2.0, 0.0, 1.0, 1.05, 1.2, 1.414, 4.0, 0.5, -1.0};
  // Down to 1e-4 of the box: smaller bounds are slow (up to the refused 5e7 tets), not wrong.
  static constexpr double kVolume[] = {0.0, 0.1, 0.01, 1e-3, 1e-4, -1.0};
  TetrahedralizeOptions o;
  o.quality = d.PickValueInArray(kQuality);
  o.max_relative_volume = d.PickValueInArray(kVolume);
  o.preserve_surface = d.ConsumeBool();
  o.weld_tolerance = d.ConsumeBool() ? 0.0 : std::ldexp(1.0, -d.ConsumeIntegralInRange<int>(1, 60));
  return o;
}

// With TETDEFORM_FUZZ_DUMP=FILE, a replayed input is written as an OBJ with the options in its
// first line: how a TetGen crash or hang found here becomes a test of the isolated mesher
// (tests/python/test_mesher_isolation.py reads these files).
void dump(const char* path, const shapes::Surface& s, const TetrahedralizeOptions& o) {
  std::FILE* f = std::fopen(path, "w");
  if (f == nullptr) return;
  std::fprintf(f, "# quality=%.17g max_relative_volume=%.17g preserve_surface=%d weld_tolerance=%.17g\n",
               o.quality, o.max_relative_volume, o.preserve_surface ? 1 : 0, o.weld_tolerance);
  for (Eigen::Index i = 0; i < s.V.rows(); ++i)
    std::fprintf(f, "v %.17g %.17g %.17g\n", s.V(i, 0), s.V(i, 1), s.V(i, 2));
  for (Eigen::Index i = 0; i < s.F.rows(); ++i)
    std::fprintf(f, "f %d %d %d\n", s.F(i, 0) + 1, s.F(i, 1) + 1, s.F(i, 2) + 1);
  std::fclose(f);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  FuzzedDataProvider d(data, size);
  shapes::Surface s;
  if (d.ConsumeBool()) {
    s.V = fuzz::points(d, 24);
    s.F = fuzz::indexTable<Triangles>(d, 48, static_cast<int>(s.V.rows()));
  } else {
    s = bentShape(d);
  }
  const TetrahedralizeOptions o = options(d);
  if (const char* path = std::getenv("TETDEFORM_FUZZ_DUMP")) dump(path, s, o);
  const SurfaceReport report = checkSurface(s.V, s.F, o.weld_tolerance, d.ConsumeBool());
  if (report.message().empty()) __builtin_trap();
  try {
    const TetrahedralizeResult r = tetrahedralize(s.V, s.F, o);
    if (r.vertices.rows() < s.V.rows() || r.vertices.topRows(s.V.rows()) != s.V) __builtin_trap();
    if (r.num_surface_vertices != s.V.rows()) __builtin_trap();
    if (r.tets.size() && (r.tets.minCoeff() < 0 || r.tets.maxCoeff() >= r.vertices.rows()))
      __builtin_trap();
  } catch (const std::invalid_argument&) {
  } catch (const std::runtime_error&) {
  }
  return 0;
}
