"""Points embedded in a tet cage (free-form deformation): Embedding, embed."""
import copy

import numpy as np

from . import validate as check
from .loader import native
from .mesh import TetMesh


# The blend of Phong deformation into the linear embedding that smoothed() shows: 1 is Phong
# deformation, whose kinks at cage faces are as large as the linear embedding's with the
# opposite sign, and their blend cancels most of both. 0.8 gave issue 27's three scenes in the
# default Voxel Cage the smallest p99 dihedral change across cage faces (docs/meshing.md).
DEFAULT_SMOOTHNESS = 0.8


class Embedding:
    """Points (#P) as barycentric combinations of cage tet vertices:
    P = sum_j bary_j X[vertices_j] (the linear embedding). smoothness in [0, 1]: how much of
    Phong deformation the points are shown with (smoothed(); 0: the linear embedding)."""

    def __init__(self, native_embedding, num_cage_vertices, smoothness=DEFAULT_SMOOTHNESS):
        self.native = native_embedding
        self.num_cage_vertices = num_cage_vertices
        self.smoothness = check.fraction(smoothness, "smoothness")
        # held_cage_vertices per set of groups: the same groups come back every frame of a bake.
        self.held_cache = {}
        # (cage TetMesh, (#C,) smoothness) of the smooth map apply() uses, or None: linear.
        self.shown = None

    @classmethod
    def from_arrays(cls, cage, tet, bary, vertices, outside=0, smoothness=DEFAULT_SMOOTHNESS):
        """An embedding rebuilt from its stored arrays, checked against the cage."""
        tet = check.integers(tet, "tet")
        bary = np.ascontiguousarray(bary, dtype=np.float64)
        vertices = check.index_table(vertices, "vertices", 4, cage.num_vertices)
        if bary.shape != vertices.shape or tet.shape != (len(bary),) or not np.isfinite(bary).all():
            raise ValueError("embedding arrays do not match: tet (P,), bary and vertices (P, 4)")
        check.in_range(tet, "tet", cage.num_tets)
        return cls(native.Embedding(tet, bary, vertices, int(outside)), cage.num_vertices,
                   smoothness)

    tet = property(lambda self: self.native.tet, doc="(#P,) containing (or nearest) tet")
    bary = property(lambda self: self.native.bary, doc="(#P, 4) barycentric coordinates")
    vertices = property(lambda self: self.native.vertices, doc="(#P, 4) cage vertices weighed")
    outside = property(lambda self: self.native.outside, doc="points in no tet (extrapolated)")
    num_points = property(lambda self: self.native.num_points)

    def smoothed(self, cage, linear_vertices):
        """This embedding as a solve of `cage` shows the points: a copy whose apply() is the
        smooth embedding (Phong deformation blended in by smoothness) in `cage` (the TetMesh
        being deformed, e.g. in the solve frame: its rest is the cage the points were
        embedded in), kept linear at linear_vertices (cage vertices, e.g. those of the tets
        holding constrained points, whose linear rows the solver meets) and faded to smooth
        over the tets next to them. Itself at smoothness 0. Constraint rows (points()) stay
        linear."""
        if self.smoothness == 0.0:
            return self
        if not isinstance(cage, TetMesh) or cage.num_vertices != self.num_cage_vertices:
            raise ValueError("the cage must be the TetMesh this embedding was made in")
        view = copy.copy(self)
        smoothness = np.full(self.num_cage_vertices, self.smoothness)
        smoothness[check.integers(linear_vertices, "linear_vertices")] = 0.0
        view.shown = (cage, smoothness)
        return view

    def apply(self, cage_positions, out=None):
        """Positions (#P, 3) of the points in deformed cage positions (#C, 3); written into
        `out` (a writable C-contiguous float64 (#P, 3) array, reused across calls) if given."""
        X = check.points(cage_positions, "cage_positions", self.num_cage_vertices)
        if out is None:
            if self.shown is None:
                return native.apply_embedding(self.native, X)
            out = np.empty((self.num_points, 3))
        if not (isinstance(out, np.ndarray) and out.dtype == np.float64 and out.flags.c_contiguous
                and out.flags.writeable and out.shape == (self.num_points, 3)):
            raise ValueError(f"out must be a writable C-contiguous float64 array of shape "
                             f"({self.num_points}, 3)")
        if self.shown is None:
            native.apply_embedding_into(self.native, X, out)
        else:
            cage, smoothness = self.shown
            native.apply_smooth_embedding_into(self.native, cage.native, smoothness, X, out)
        return out

    def points(self, indices):
        """The points `indices` as weighted vertices: (vertices (k, 4), weights (k, 4))."""
        return native.embedded_points(self.native, np.ascontiguousarray(indices, dtype=np.int32))


def embed(cage, points, smoothness=DEFAULT_SMOOTHNESS):
    """Embeds points (#P, 3) in the cage (a TetMesh); smoothness: as Embedding."""
    if not isinstance(cage, TetMesh):
        raise ValueError(f"cage must be a TetMesh, got {type(cage).__name__}")
    P = check.points(points, "points")
    return Embedding(native.embed(cage.vertices, cage.tets, P), cage.num_vertices, smoothness)
