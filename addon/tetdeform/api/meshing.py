"""Making tet meshes: the surface check, TetGen (in a child process, mesher.py) and cages."""
import numpy as np

from .. import mesher
from . import validate as check
from .loader import native
from .mesh import TetMesh


def check_surface(V, F, check_self_intersections=True):
    """The native surface report: .ok, .closed_manifold, .message, a count per problem, and
    .intersecting_faces (#pairs, 2): the self-intersecting pairs of face indices (the exact test:
    it does not depend on the surface's scale)."""
    V, F = check.surface(V, F)
    return native.check_surface(V, F, 0.0, bool(check_self_intersections))


def tetrahedralize(V, F, quality=2.0, max_volume=0.0, max_relative_volume=0.0, time_limit=None,
                   cancel=None):
    """Tets filling the closed manifold triangle surface V (#V, 3), F (#F, 3) with TetGen.

    quality bounds the radius-edge ratio (0: no refinement); max_volume bounds tet volumes
    (absolute), max_relative_volume as a fraction of the bounding box (0: no bound). No Steiner
    points are put on the surface, so vertex i of the result is vertex i of V. With quality > 0,
    tets whose four vertices are all on the surface and which span more than the surface
    triangles around them (across a thin part) get interior vertices too: a mesh bind holds the
    surface, and such a tet would keep whatever shape a target surface gives its far-apart
    corners (compatible_state could not fill a twisted bar).

    A surface TetGen cannot take raises ValueError, its .reason the problem alone (no advice).
    TetGen runs in a child process (mesher.py): a crash or hang in it raises RuntimeError here.
    time_limit: seconds it may take (None: mesher.DEFAULT_TIME_LIMIT, 120); cancel: a
    CancelToken whose cancel() stops it from another thread."""
    V, F = check.surface(V, F)
    if quality < 0 or max_volume < 0 or max_relative_volume < 0:
        raise ValueError("quality, max_volume and max_relative_volume must be >= 0")
    try:
        built = mesher.run("tetrahedralize", V, F, float(quality), float(max_volume),
                           float(max_relative_volume), time_limit=time_limit, cancel=cancel)
    except ValueError as error:
        refusal = ValueError(f"{error} Open or non-manifold meshes need a cage: use cage(V, F).")
        refusal.reason = str(error)  # without that advice, for callers that give their own
        raise refusal from None
    return TetMesh.from_native_tuple(built)


def cage(V, F=None, kind="voxel", resolution=None, margin=1, padding=0.05, quality=2.0,
         max_volume=0.0, max_relative_volume=0.0, time_limit=None, cancel=None):
    """A tet cage to deform instead of a mesh TetGen cannot take; embed() the mesh into it.

    kind "voxel": the voxels surface V, F touches and encloses, `resolution` (16) voxels along
    the longest side of its faces' bounding box (vertices in no face do not count), dilated by
    `margin`; "box": a grid of `resolution` (4) cells over the
    bounding box of V grown by `padding`; "user": V, F is the user's own closed cage surface,
    tetrahedralized with quality, max_volume, max_relative_volume, time_limit and cancel as in
    tetrahedralize()."""
    if kind == "box":
        return TetMesh.from_native_tuple(
            native.box_cage(check.points(V, "V"), int(resolution or 4), float(padding)))
    if F is None:
        raise ValueError(f"a {kind!r} cage needs the faces F")
    V, F = check.surface(V, F)
    if kind == "voxel":
        resolution = int(resolution or 16)
        if resolution < 1 or margin < 0:
            raise ValueError("resolution must be >= 1 and margin >= 0")
        # Only the faces size the grid: one stray loose vertex far off would coarsen every voxel
        # (13,512 tets to 2,658 on a body). embed() still takes loose vertices, from the nearest
        # tet when they are outside the cage.
        used = np.unique(F)
        index = np.zeros(len(V), np.int32)
        index[used] = np.arange(len(used), dtype=np.int32)
        return TetMesh.from_native_tuple(
            native.voxel_cage(V[used], index[F], resolution, int(margin)))
    if kind == "user":
        try:
            # The cage's own vertices need not survive: Steiner points on its surface let TetGen
            # meet the quality and volume bounds even for a low-poly cage.
            built = mesher.run("user_cage", V, F, float(quality), float(max_volume),
                               float(max_relative_volume), preserve_surface=False,
                               time_limit=time_limit, cancel=cancel)
        except ValueError as error:
            raise ValueError(f"the user cage must be a closed manifold surface: {error}") from None
        return TetMesh.from_native_tuple(built)
    raise ValueError(f"unknown cage kind {kind!r}: choose voxel, box or user")
