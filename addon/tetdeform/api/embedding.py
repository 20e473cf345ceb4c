"""Points embedded in a tet cage (free-form deformation): Embedding, embed."""
import numpy as np

from . import validate as check
from .loader import native
from .mesh import TetMesh


class Embedding:
    """Points (#P) as barycentric combinations of cage tet vertices:
    P = sum_j bary_j X[vertices_j]."""

    def __init__(self, native_embedding, num_cage_vertices):
        self.native = native_embedding
        self.num_cage_vertices = num_cage_vertices
        # held_cage_vertices per set of groups: the same groups come back every frame of a bake.
        self.held_cache = {}

    @classmethod
    def from_arrays(cls, cage, tet, bary, vertices, outside=0):
        """An embedding rebuilt from its stored arrays, checked against the cage."""
        tet = check.integers(tet, "tet")
        bary = np.ascontiguousarray(bary, dtype=np.float64)
        vertices = check.index_table(vertices, "vertices", 4, cage.num_vertices)
        if bary.shape != vertices.shape or tet.shape != (len(bary),) or not np.isfinite(bary).all():
            raise ValueError("embedding arrays do not match: tet (P,), bary and vertices (P, 4)")
        check.in_range(tet, "tet", cage.num_tets)
        return cls(native.Embedding(tet, bary, vertices, int(outside)), cage.num_vertices)

    tet = property(lambda self: self.native.tet, doc="(#P,) containing (or nearest) tet")
    bary = property(lambda self: self.native.bary, doc="(#P, 4) barycentric coordinates")
    vertices = property(lambda self: self.native.vertices, doc="(#P, 4) cage vertices weighed")
    outside = property(lambda self: self.native.outside, doc="points in no tet (extrapolated)")
    num_points = property(lambda self: self.native.num_points)

    def apply(self, cage_positions, out=None):
        """Positions (#P, 3) of the points in deformed cage positions (#C, 3); written into
        `out` (a writable C-contiguous float64 (#P, 3) array, reused across calls) if given."""
        X = check.points(cage_positions, "cage_positions", self.num_cage_vertices)
        if out is None:
            return native.apply_embedding(self.native, X)
        if not (isinstance(out, np.ndarray) and out.dtype == np.float64 and out.flags.c_contiguous
                and out.flags.writeable and out.shape == (self.num_points, 3)):
            raise ValueError(f"out must be a writable C-contiguous float64 array of shape "
                             f"({self.num_points}, 3)")
        native.apply_embedding_into(self.native, X, out)
        return out

    def points(self, indices):
        """The points `indices` as weighted vertices: (vertices (k, 4), weights (k, 4))."""
        return native.embedded_points(self.native, np.ascontiguousarray(indices, dtype=np.int32))


def embed(cage, points):
    """Embeds points (#P, 3) in the cage (a TetMesh)."""
    if not isinstance(cage, TetMesh):
        raise ValueError(f"cage must be a TetMesh, got {type(cage).__name__}")
    P = check.points(points, "points")
    return Embedding(native.embed(cage.vertices, cage.tets, P), cage.num_vertices)
