// Procedural bar meshes: a structured grid of cubes split into tets.
#pragma once
#include "tetdeform/tet_mesh.h"

namespace tetdeform {

// A box [0,sx] x [0,sy] x [0,sz] with nx*ny*nz cells, each split into 5 or 6 tets (5: alternating
// orientation so faces match; 6: Kuhn split around the main diagonal). Returns a validated mesh.
TetMesh makeBar(int nx, int ny, int nz, double sx, double sy, double sz, int tets_per_cell = 6);

// A 1 x 1 x 4 bar (long axis z) of about `tets` tets.
TetMesh makeBarWithTets(int tets, int tets_per_cell = 6);

// Vertices of mesh with coordinate `axis` within tol of value.
std::vector<int> verticesWhere(const TetMesh& mesh, int axis, double value, double tol = 1e-9);

// Vertices of mesh on its bounding box (the surface of a bar), in index order.
std::vector<int> boxSurfaceVertices(const TetMesh& mesh, double tol = 1e-9);

// X (#N by 3) twisted about the vertical line through (cx, cy): a point at height z turns by
// degrees * z / length (what Blender's Simple Deform twist does to a bar).
Points twistAboutVertical(const Points& X, double degrees, double length, double cx = 0.5,
                          double cy = 0.5);

// X (#N by 3) of the bar [0,1] x [0,1] x [0,length] bent in the y-z plane by pure bending: the
// centre line's tangent turns by theta(z) towards +y, the cross-sections stay rigid and turn with
// it (the inside of the bend compressed, the outside stretched). `turn` (radians) is the final
// angle; theta grows uniformly (a circular arc) or, with elbow, smoothly in the middle half of
// the bar only (a joint between two straight parts).
Points bendBar(const Points& X, double length, double turn, bool elbow = false);

}  // namespace tetdeform
