// Voxel and box cages and the embedding of points in them, on raw triangle soups (open,
// non-manifold, degenerate: what the cages exist for) at every scale. Promises checked: the
// surface's own vertices lie inside a voxel cage and inside a box cage (so none is extrapolated),
// and applying an embedding to the undeformed cage gives the points back.
#include <stdexcept>

#include "fuzz_input.h"
#include "tetdeform/cage.h"
#include "tetdeform/embedding.h"

using namespace tetdeform;

namespace {

// Scales at which voxel coordinates and barycentric coordinates keep their precision: far
// beyond them (a box of 1e-300 split into voxels of 1e-302) round-off decides, not geometry.
bool saneExtent(const Points& V) {
  if (V.rows() == 0 || !V.allFinite()) return false;
  const double extent = (V.colwise().maxCoeff() - V.colwise().minCoeff()).maxCoeff();
  const double far = V.cwiseAbs().maxCoeff();
  return extent > 1e-150 && far < 1e150 && (extent == 0 || far / extent < 1e6);
}

// The embedding of P in cage reproduces P from the rest cage (relative to the cage's size).
void checkEmbedding(const TetrahedralizeResult& cage, const Points& P, bool all_inside) {
  const Embedding e = embed(cage.vertices, cage.tets, P);
  if (P.rows() == 0) return;
  if (all_inside && e.outside != 0) __builtin_trap();
  // Extrapolated points are approximations by design; at absurd scales round-off rules.
  if (e.outside != 0 || !saneExtent(cage.vertices)) return;
  const Points back = applyEmbedding(e, cage.vertices);
  const double size = (cage.vertices.colwise().maxCoeff() - cage.vertices.colwise().minCoeff())
                          .norm();
  if (!((back - P).rowwise().norm().maxCoeff() <= 1e-6 * size)) __builtin_trap();
  if (P.rows() > 0) embeddedPoints(e, {0, static_cast<int>(P.rows()) - 1});
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  FuzzedDataProvider d(data, size);
  Points V = fuzz::points(d, 32);
  V *= fuzz::magnitude(d);
  const Triangles F = fuzz::indexTable<Triangles>(d, 48, static_cast<int>(V.rows()));
  VoxelCageOptions o;
  o.resolution = d.ConsumeIntegralInRange<int>(-1, 40);
  o.margin = d.ConsumeIntegralInRange<int>(-1, 3);
  const int box_resolution = d.ConsumeIntegralInRange<int>(0, 8);
  const double padding = d.ConsumeFloatingPointInRange<double>(-0.1, 1.0);
  const Points P = fuzz::points(d, 16) * fuzz::magnitude(d);
  try {
    const TetrahedralizeResult voxels = voxelCage(V, F, o);
    checkEmbedding(voxels, V, saneExtent(V));
    checkEmbedding(voxels, P, false);
  } catch (const std::invalid_argument&) {
  }
  try {
    const TetrahedralizeResult box = boxCage(V, box_resolution, padding);
    checkEmbedding(box, V, saneExtent(V));
    checkEmbedding(box, P, false);
  } catch (const std::invalid_argument&) {
  }
  // A cage straight from the bytes: TetMesh must refuse what is not a valid tet mesh.
  try {
    const TetrahedralizeResult raw{V, fuzz::indexTable<Tets>(d, 24, static_cast<int>(V.rows())), 0};
    checkEmbedding(raw, P, false);
  } catch (const std::invalid_argument&) {
  }
  return 0;
}
