// Tetrahedralizes a closed manifold triangle surface with TetGen, keeping the surface vertices.
#pragma once
#include <string>

#include "tetdeform/types.h"

namespace tetdeform {

struct TetrahedralizeOptions {
  double quality = 2.0;            // radius-edge ratio bound (>= 1), 0 = no quality refinement
  double max_volume = 0;           // absolute tet volume bound, 0 = none
  double max_relative_volume = 0;  // volume bound as a fraction of the bounding box, 0 = none
  bool preserve_surface = true;    // no Steiner points on the boundary: output vertices
                                   // 0..#V-1 are the input vertices in order
  double weld_tolerance = 0;       // vertices this close count as duplicates (refused)
  // With quality > 0 and preserve_surface: interior vertices (Steiner points) in every tet whose
  // four vertices are on the surface and which spans more than the surface triangles around
  // it, such as tets across a thin part. A mesh bind holds the surface vertices, so such a tet
  // keeps whatever shape the target surface gives its far-apart corners (a twisted bar turns it
  // inside out) and no interior vertex can fix it.
  bool interior_vertices = true;
};

struct TetrahedralizeResult {
  Points vertices;               // #N by 3; the first num_surface_vertices are the input ones
  Tets tets;                     // #T by 4, positively oriented
  int num_surface_vertices = 0;  // input surface vertices at the front, 0 for generated cages
};

// Tets filling surface V (#V by 3), F (#F by 3). Throws std::invalid_argument with the surface
// report's message when the surface is not a clean closed manifold or an option is out of range,
// std::runtime_error when TetGen fails.
TetrahedralizeResult tetrahedralize(const Points& V, const Triangles& F,
                                    const TetrahedralizeOptions& opt = {});

// The user-facing reason for an error code TetGen throws in library mode.
std::string tetgenErrorMessage(int code);

}  // namespace tetdeform
