// Checks that a triangle surface can be tetrahedralized: closed, manifold, free of degenerate
// faces, duplicate vertices and self-intersections. Also welds near-duplicate vertices.
#pragma once
#include <array>
#include <string>
#include <vector>

#include "tetdeform/types.h"

namespace tetdeform {

// Counts of every problem found on a surface; all zero means TetGen can take it.
struct SurfaceReport {
  int vertices = 0;
  int faces = 0;
  int boundary_edges = 0;        // edges with one incident face
  int nonmanifold_edges = 0;     // edges with three or more incident faces
  int nonmanifold_vertices = 0;  // vertices whose incident faces form several fans
  int degenerate_faces = 0;      // repeated indices or zero area
  int duplicate_faces = 0;       // faces on the same three vertices as an earlier face
  int duplicate_vertices = 0;    // vertices within the weld tolerance of an earlier vertex
  int self_intersections = 0;    // pairs of faces that meet off their shared vertices (below)
  int bad_indices = 0;           // face indices out of range
  int nonfinite_vertices = 0;    // NaN or infinite coordinates
  double weld_tolerance = 0;     // the distance duplicates were counted within
  // The self-intersecting pairs (face indices, lower first) in order, and the vertices of the
  // first pair's two faces (when there is one).
  std::vector<std::array<int, 2>> intersecting_faces;
  std::array<int, 6> first_intersection{};
  // The vertices of the first duplicate face (when there is one).
  std::array<int, 3> first_duplicate{};

  // True when every edge has exactly two faces and every vertex a single fan.
  bool closedManifold() const;
  // True when no problem was found.
  bool ok() const;
  // One user-facing sentence naming every problem found, or "surface is ok".
  std::string message() const;
  // "the triangles through vertices 4 5 7 and 8 9 13": the first self-intersecting pair.
  std::string firstIntersection() const;
};

// Report on surface V (#V by 3), F (#F by 3). Vertices closer than weld_tolerance count as
// duplicates (exactly equal ones always do). A face on the same three vertices as an earlier
// one (either orientation) is a duplicate face, counted as that alone: the edge, vertex and
// intersection counts leave it out. Self-intersections are tested only when asked,
// exactly (exact orientation signs: the answer does not depend on the surface's scale), after
// welding: two faces intersect when they meet anywhere while sharing no vertex, off their
// vertex while sharing one, by folding onto each other (coplanar, on one side) while sharing an
// edge, and always when they share all three vertices.
SurfaceReport checkSurface(const Points& V, const Triangles& F, double weld_tolerance = 0,
                           bool check_self_intersections = true);

// A surface with near-duplicate vertices merged.
struct Welded {
  Points V;              // #W by 3 kept vertices, in order of first occurrence
  Triangles F;           // #G by 3 faces reindexed; faces that collapsed are dropped
  std::vector<int> map;  // #V input vertex -> welded vertex
};

// Merges vertices of V (#V by 3) within tolerance of each other and reindexes F (#F by 3).
Welded weldVertices(const Points& V, const Triangles& F, double tolerance);

}  // namespace tetdeform
