"""Tetrahedral meshes: TetMesh, the procedural bar, boundary faces."""
import numpy as np

from . import validate as check
from .loader import native


class TetMesh:
    """A tetrahedral mesh: rest vertices (#V, 3) and tets (#T, 4), validated and positively
    oriented (negatively oriented tets are reordered, see flipped_count).

    num_surface_vertices: how many leading vertices are the vertices of the surface the mesh was
    made from (all of them for a plain mesh, 0 for a cage)."""

    def __init__(self, V, T, num_surface_vertices=None):
        V = check.points(V, "V")
        T = check.index_table(T, "T", 4, len(V))
        if len(T) == 0:
            raise ValueError("T has no tets")
        ordered = np.sort(T, axis=1)
        repeated = (ordered[:, 1:] == ordered[:, :-1]).any(axis=1)
        if repeated.any():
            t = int(np.argmax(repeated))
            raise ValueError(f"tet {t} repeats a vertex: {T[t].tolist()}")
        self.native = native.TetMesh(V, T)
        self.num_surface_vertices = (len(V) if num_surface_vertices is None
                                     else int(num_surface_vertices))

    @classmethod
    def from_native_tuple(cls, built):
        vertices, tets, num_surface = built
        return cls(vertices, tets, num_surface)

    vertices = property(lambda self: self.native.rest, doc="(#V, 3) rest positions (read-only)")
    tets = property(lambda self: self.native.tets, doc="(#T, 4) vertex indices (read-only)")
    num_vertices = property(lambda self: self.native.num_vertices)
    num_tets = property(lambda self: self.native.num_tets)
    volume = property(lambda self: self.native.total_rest_volume, doc="total rest volume")
    tet_volumes = property(lambda self: self.native.rest_volumes, doc="(#T,) rest volumes")
    flipped_count = property(lambda self: self.native.flipped_count)

    def __repr__(self):
        return f"TetMesh({self.num_vertices} vertices, {self.num_tets} tets)"


def bar(cells=(4, 4, 16), size=(1.0, 1.0, 4.0), tets_per_cell=6):
    """The procedural bar [0,sx]x[0,sy]x[0,sz] of nx*ny*nz cubes split into tets."""
    nx, ny, nz = (int(c) for c in cells)
    if min(nx, ny, nz) < 1 or min(size) <= 0 or tets_per_cell not in (5, 6):
        raise ValueError("cells must be >= 1, size > 0 and tets_per_cell 5 or 6")
    made = native.make_bar(nx, ny, nz, *map(float, size), tets_per_cell)
    return TetMesh(made.rest, made.tets)


def boundary_faces(T):
    """The triangles (m, 3) used by exactly one of the positively oriented tets T, facing out."""
    T = np.asarray(T)
    # Faces opposite vertex 0, 1, 2, 3, each ordered so its normal points away from that vertex.
    faces = np.concatenate([T[:, [1, 2, 3]], T[:, [0, 3, 2]], T[:, [0, 1, 3]], T[:, [0, 2, 1]]])
    _, first, counts = np.unique(np.sort(faces, axis=1), axis=0, return_index=True,
                                 return_counts=True)
    return faces[np.sort(first[counts == 1])].astype(np.int32)
