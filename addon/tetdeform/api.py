"""Plain-Python API of tetdeform: numpy in, numpy out, no bpy.

    import numpy as np, tetdeform as td
    mesh = td.tetrahedralize(V, F)                       # or td.cage(V, F) for open meshes
    result = td.deform(mesh, anchors=bottom, handles=top, targets=top_positions)
    result.positions, result.stats["volume_ratio"]
    # volume kept under axial load too, and a region grown 1.5x (the paper's Fig. 5):
    U = td.region_scale(mesh, weights, 1.5)              # weights (#V,) in [0, 1]
    result = td.deform(mesh, bottom, top, top_positions, tet_scale=U,
                       volume_stiffness=td.DEFAULT_VOLUME_STIFFNESS)

Every function checks its input here, in Python, and raises ValueError naming the problem before
anything reaches the native solver (shapes, dtypes, index ranges, finite values, anchors that
are also handles). Index arrays are int32 and positions float64 C-contiguous arrays on the native
side, so converted arrays are handed over without a further copy.
"""
import sys

import numpy as np

from . import mesher


def _load_failure(error):
    """What to tell the user when _native does not load, by its real cause: a shared library
    the module needs is missing, or the module is not built for this Python (whose version is
    the one that counts; Blender's sys.executable is Blender itself, not an interpreter)."""
    import glob
    import os
    text = str(error)
    here = os.path.dirname(os.path.abspath(__file__))
    version = f"{sys.version_info.major}.{sys.version_info.minor}"
    built = [os.path.basename(p) for p in glob.glob(os.path.join(here, "_native*.so"))]
    # The dynamic loader names the library it could not use first ("libx.so.1: reason").
    library = os.path.basename(text.split(":")[0].strip())
    if ".so" in library and not library.startswith("_native"):
        return (f"tetdeform: the native module needs the shared library {library}, which this "
                f"machine lacks or cannot load ({text}). Install it (on Debian/Ubuntu: TetGen "
                "is libtet1.5, CHOLMOD libcholmod3, OpenMP libgomp1), or use a zip that "
                "bundles it")
    if not built:
        return (f"tetdeform: the native module _native is not built ({text}). Build it for "
                f"Python {version}: TETDEFORM_PYTHON=<a python{version}> bash scripts/setup.sh")
    return (f"tetdeform: cannot load the native module ({text}). Found {', '.join(built)}; this "
            f"Python is {version} ({sys.version.split()[0]}): a module loads only into the "
            f"Python minor version it was built for. Build it with TETDEFORM_PYTHON=<a "
            f"python{version}> bash scripts/setup.sh")


try:
    from . import _native
except ImportError as error:
    raise ImportError(_load_failure(error)) from error

__all__ = ["TetMesh", "Embedding", "Deformation", "DeformResult", "CancelToken", "METRICS",
           "DEFAULT_VOLUME_STIFFNESS", "tetrahedralize", "cage", "embed", "deform", "metrics",
           "check_surface", "bar", "boundary_faces", "vertex_distortion", "region_scale",
           "CompatibleState", "MorphResult", "compatible_state", "fit_cage", "interpolate",
           "morph_sequence", "deformation_gradients", "transfer", "rigid_fit", "meshik",
           "Session"]

METRICS = tuple(_native.metric_names())  # "lsd", "imr", "arap", "stretch"
# The volume_stiffness to offer when volume matters: the bar's +-37.5% stretch keeps its volume
# within about 2% with it, bends and twists within 0.1% (README, "Volume"). 0 is the paper's LSD.
DEFAULT_VOLUME_STIFFNESS = float(_native.DEFAULT_VOLUME_STIFFNESS)
CancelToken = _native.CancelToken
# Solver statuses whose positions are a usable deformation.
_USABLE = ("converged", "iteration_limit", "time_limit")
_OPTION_NAMES = tuple(name for name in dir(_native.SolverOptions()) if not name.startswith("_"))


# --- input checks -------------------------------------------------------------------------

def _points(a, name, rows=None):
    """a as a C-contiguous float64 (n, 3) array of finite values."""
    try:
        p = np.ascontiguousarray(a, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{name} must be an (n, 3) array of numbers: {error}") from None
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"{name} must have shape (n, 3), got {p.shape}")
    if rows is not None and p.shape[0] != rows:
        raise ValueError(f"{name} must have {rows} rows, got {p.shape[0]}")
    bad = ~np.isfinite(p).all(axis=1)
    if bad.any():
        first = int(np.argmax(bad))
        raise ValueError(f"{name} has {int(bad.sum())} points that are not finite numbers (the "
                         f"first is point {first}: {tuple(p[first].tolist())})")
    return p


def _integers(a, name):
    """a as an int32 array, refusing floats with a fractional part and booleans."""
    arr = np.asarray(a)
    if arr.size == 0:
        return np.zeros(arr.shape, dtype=np.int32)
    integral, floating = np.issubdtype(arr.dtype, np.integer), np.issubdtype(arr.dtype, np.floating)
    if arr.dtype == bool or not (integral or floating):
        raise ValueError(f"{name} must hold integer indices, got dtype {arr.dtype}")
    if floating and not (np.isfinite(arr).all() and (arr == np.round(arr)).all()):
        raise ValueError(f"{name} must hold integer indices, got non-integral values")
    if arr.min() < np.iinfo(np.int32).min or arr.max() > np.iinfo(np.int32).max:
        raise ValueError(f"{name} has indices beyond the int32 range")  # the cast would wrap them
    return np.ascontiguousarray(arr, dtype=np.int32)


def _index_table(a, name, columns, count):
    """a as an int32 (m, columns) table of indices into `count` vertices."""
    t = _integers(a, name)
    if t.ndim != 2 or t.shape[1] != columns:
        raise ValueError(f"{name} must have shape (m, {columns}), got {t.shape}")
    _in_range(t, name, count)
    return t


def _in_range(idx, name, count):
    if idx.size and (idx.min() < 0 or idx.max() >= count):
        bad = idx[(idx < 0) | (idx >= count)].ravel()[0]
        raise ValueError(f"{name} has index {int(bad)} outside 0..{count - 1}")


def _vertex_set(a, name, count):
    """a as a 1-D int32 array of distinct indices into `count` points."""
    idx = _integers(np.ravel(a) if np.ndim(a) == 0 else a, name)
    if idx.ndim != 1:
        raise ValueError(f"{name} must be a 1-D list of vertex indices, got shape {idx.shape}")
    _in_range(idx, name, count)
    unique, counts = np.unique(idx, return_counts=True)
    if (counts > 1).any():
        raise ValueError(f"{name} lists vertex {int(unique[counts > 1][0])} more than once")
    return idx


def _transform(a, name):
    """a as a finite affine 4x4 matrix (last row 0 0 0 1)."""
    m = np.ascontiguousarray(a, dtype=np.float64)
    if m.shape != (4, 4) or not np.isfinite(m).all():
        raise ValueError(f"{name} must be a finite 4x4 matrix")
    if not np.allclose(m[3], (0.0, 0.0, 0.0, 1.0)):
        raise ValueError(f"{name} must be affine: its last row must be 0 0 0 1, "
                         f"got {m[3].tolist()}")
    if abs(np.linalg.det(m[:3, :3])) < 1e-12:
        raise ValueError(f"{name} is singular: it would flatten the handle")
    return m


def _metric(name):
    if name not in METRICS:
        raise ValueError(f"unknown metric {name!r}: choose one of {', '.join(METRICS)}")
    return name


def _volume_stiffness(value, metric):
    """value as a float >= 0; a positive one only with a barrier metric."""
    try:
        kappa = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"volume_stiffness must be a number, got {value!r}") from None
    if not (np.isfinite(kappa) and kappa >= 0.0):
        raise ValueError(f"volume_stiffness must be a finite number >= 0, got {value!r}")
    if kappa > 0.0 and not _native.has_barrier(metric):
        raise ValueError(f"volume_stiffness needs a barrier metric (lsd or imr), not {metric!r}")
    return kappa


def _tet_scale(U, mesh):
    """U as a C-contiguous float64 (#T, 3, 3) array of finite, orientation-preserving maps; None
    stays None (no targets)."""
    if U is None:
        return None
    try:
        U = np.ascontiguousarray(U, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise ValueError(f"tet_scale must be a (#T, 3, 3) array of numbers: {error}") from None
    if U.shape != (mesh.num_tets, 3, 3):
        raise ValueError(f"tet_scale must have shape ({mesh.num_tets}, 3, 3), got {U.shape}")
    finite = np.isfinite(U).all(axis=(1, 2))
    if not finite.all():
        raise ValueError(f"tet_scale of tet {int(np.argmin(finite))} is not finite")
    det = np.linalg.det(U)
    bad = ~(det > 1e-12)
    if bad.any():
        t = int(np.argmax(bad))
        raise ValueError(f"tet_scale of tet {t} has det {det[t]:.3g}: a target map must keep "
                         "orientation (det > 0)")
    return U


def _surface(V, F):
    V = _points(V, "V")
    return V, _index_table(F, "F", 3, len(V))


# --- meshes -------------------------------------------------------------------------------

class TetMesh:
    """A tetrahedral mesh: rest vertices (#V, 3) and tets (#T, 4), validated and positively
    oriented (negatively oriented tets are reordered, see flipped_count).

    num_surface_vertices: how many leading vertices are the vertices of the surface the mesh was
    made from (all of them for a plain mesh, 0 for a cage)."""

    def __init__(self, V, T, num_surface_vertices=None):
        V = _points(V, "V")
        T = _index_table(T, "T", 4, len(V))
        if len(T) == 0:
            raise ValueError("T has no tets")
        ordered = np.sort(T, axis=1)
        repeated = (ordered[:, 1:] == ordered[:, :-1]).any(axis=1)
        if repeated.any():
            t = int(np.argmax(repeated))
            raise ValueError(f"tet {t} repeats a vertex: {T[t].tolist()}")
        self._native = _native.TetMesh(V, T)
        self.num_surface_vertices = (len(V) if num_surface_vertices is None
                                     else int(num_surface_vertices))

    @classmethod
    def _from_native_tuple(cls, built):
        vertices, tets, num_surface = built
        return cls(vertices, tets, num_surface)

    vertices = property(lambda self: self._native.rest, doc="(#V, 3) rest positions (read-only)")
    tets = property(lambda self: self._native.tets, doc="(#T, 4) vertex indices (read-only)")
    num_vertices = property(lambda self: self._native.num_vertices)
    num_tets = property(lambda self: self._native.num_tets)
    volume = property(lambda self: self._native.total_rest_volume, doc="total rest volume")
    tet_volumes = property(lambda self: self._native.rest_volumes, doc="(#T,) rest volumes")
    flipped_count = property(lambda self: self._native.flipped_count)

    def __repr__(self):
        return f"TetMesh({self.num_vertices} vertices, {self.num_tets} tets)"


def check_surface(V, F, check_self_intersections=True):
    """The native surface report: .ok, .closed_manifold, .message, a count per problem, and
    .intersecting_faces (#pairs, 2): the self-intersecting pairs of face indices (the exact test:
    it does not depend on the surface's scale)."""
    V, F = _surface(V, F)
    return _native.check_surface(V, F, 0.0, bool(check_self_intersections))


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

    TetGen runs in a child process (mesher.py): a crash or hang in it raises RuntimeError here.
    time_limit: seconds it may take (None: mesher.DEFAULT_TIME_LIMIT, 120); cancel: a
    CancelToken whose cancel() stops it from another thread."""
    V, F = _surface(V, F)
    if quality < 0 or max_volume < 0 or max_relative_volume < 0:
        raise ValueError("quality, max_volume and max_relative_volume must be >= 0")
    try:
        built = mesher.run("tetrahedralize", V, F, float(quality), float(max_volume),
                           float(max_relative_volume), time_limit=time_limit, cancel=cancel)
    except ValueError as error:
        hint = "Open or non-manifold meshes need a cage: use cage(V, F)."
        raise ValueError(f"{error} {hint}") from None
    return TetMesh._from_native_tuple(built)


def cage(V, F=None, kind="voxel", resolution=None, margin=1, padding=0.05, quality=2.0,
         max_volume=0.0, max_relative_volume=0.0, time_limit=None, cancel=None):
    """A tet cage to deform instead of a mesh TetGen cannot take; embed() the mesh into it.

    kind "voxel": the voxels surface V, F touches and encloses, `resolution` (16) voxels along
    the longest side, dilated by `margin`; "box": a grid of `resolution` (4) cells over the
    bounding box of V grown by `padding`; "user": V, F is the user's own closed cage surface,
    tetrahedralized with quality, max_volume, max_relative_volume, time_limit and cancel as in
    tetrahedralize()."""
    if kind == "box":
        return TetMesh._from_native_tuple(
            _native.box_cage(_points(V, "V"), int(resolution or 4), float(padding)))
    if F is None:
        raise ValueError(f"a {kind!r} cage needs the faces F")
    V, F = _surface(V, F)
    if kind == "voxel":
        resolution = int(resolution or 16)
        if resolution < 1 or margin < 0:
            raise ValueError("resolution must be >= 1 and margin >= 0")
        return TetMesh._from_native_tuple(_native.voxel_cage(V, F, resolution, int(margin)))
    if kind == "user":
        try:
            # The cage's own vertices need not survive: Steiner points on its surface let TetGen
            # meet the quality and volume bounds even for a low-poly cage.
            built = mesher.run("user_cage", V, F, float(quality), float(max_volume),
                               float(max_relative_volume), preserve_surface=False,
                               time_limit=time_limit, cancel=cancel)
        except ValueError as error:
            raise ValueError(f"the user cage must be a closed manifold surface: {error}") from None
        return TetMesh._from_native_tuple(built)
    raise ValueError(f"unknown cage kind {kind!r}: choose voxel, box or user")


def bar(cells=(4, 4, 16), size=(1.0, 1.0, 4.0), tets_per_cell=6):
    """The procedural bar [0,sx]x[0,sy]x[0,sz] of nx*ny*nz cubes split into tets."""
    nx, ny, nz = (int(c) for c in cells)
    if min(nx, ny, nz) < 1 or min(size) <= 0 or tets_per_cell not in (5, 6):
        raise ValueError("cells must be >= 1, size > 0 and tets_per_cell 5 or 6")
    made = _native.make_bar(nx, ny, nz, *map(float, size), tets_per_cell)
    return TetMesh(made.rest, made.tets)


def boundary_faces(T):
    """The triangles (m, 3) used by exactly one of the positively oriented tets T, facing out."""
    T = np.asarray(T)
    # Faces opposite vertex 0, 1, 2, 3, each ordered so its normal points away from that vertex.
    faces = np.concatenate([T[:, [1, 2, 3]], T[:, [0, 3, 2]], T[:, [0, 1, 3]], T[:, [0, 2, 1]]])
    _, first, counts = np.unique(np.sort(faces, axis=1), axis=0, return_index=True,
                                 return_counts=True)
    return faces[np.sort(first[counts == 1])].astype(np.int32)


# --- embedding ----------------------------------------------------------------------------

class Embedding:
    """Points (#P) as barycentric combinations of cage tet vertices:
    P = sum_j bary_j X[vertices_j]."""

    def __init__(self, native_embedding, num_cage_vertices):
        self._native = native_embedding
        self.num_cage_vertices = num_cage_vertices
        # _held_cage_vertices per set of groups: the same groups come back every frame of a bake.
        self._held_cache = {}

    @classmethod
    def from_arrays(cls, cage, tet, bary, vertices, outside=0):
        """An embedding rebuilt from its stored arrays, checked against the cage."""
        tet = _integers(tet, "tet")
        bary = np.ascontiguousarray(bary, dtype=np.float64)
        vertices = _index_table(vertices, "vertices", 4, cage.num_vertices)
        if bary.shape != vertices.shape or tet.shape != (len(bary),) or not np.isfinite(bary).all():
            raise ValueError("embedding arrays do not match: tet (P,), bary and vertices (P, 4)")
        _in_range(tet, "tet", cage.num_tets)
        return cls(_native.Embedding(tet, bary, vertices, int(outside)), cage.num_vertices)

    tet = property(lambda self: self._native.tet, doc="(#P,) containing (or nearest) tet")
    bary = property(lambda self: self._native.bary, doc="(#P, 4) barycentric coordinates")
    vertices = property(lambda self: self._native.vertices, doc="(#P, 4) cage vertices weighed")
    outside = property(lambda self: self._native.outside, doc="points in no tet (extrapolated)")
    num_points = property(lambda self: self._native.num_points)

    def apply(self, cage_positions, out=None):
        """Positions (#P, 3) of the points in deformed cage positions (#C, 3); written into
        `out` (a writable C-contiguous float64 (#P, 3) array, reused across calls) if given."""
        X = _points(cage_positions, "cage_positions", self.num_cage_vertices)
        if out is None:
            return _native.apply_embedding(self._native, X)
        if not (isinstance(out, np.ndarray) and out.dtype == np.float64 and out.flags.c_contiguous
                and out.flags.writeable and out.shape == (self.num_points, 3)):
            raise ValueError(f"out must be a writable C-contiguous float64 array of shape "
                             f"({self.num_points}, 3)")
        _native.apply_embedding_into(self._native, X, out)
        return out

    def points(self, indices):
        """The points `indices` as weighted vertices: (vertices (k, 4), weights (k, 4))."""
        return _native.embedded_points(self._native, np.ascontiguousarray(indices, dtype=np.int32))


def embed(cage, points):
    """Embeds points (#P, 3) in the cage (a TetMesh)."""
    if not isinstance(cage, TetMesh):
        raise ValueError(f"cage must be a TetMesh, got {type(cage).__name__}")
    P = _points(points, "points")
    return Embedding(_native.embed(cage.vertices, cage.tets, P), cage.num_vertices)


# --- deformation --------------------------------------------------------------------------

class DeformResult:
    """positions: (#V, 3) mesh (or cage) positions, the start positions unless ok; points: the
    positions of the points the anchors and handles index (the embedded points under an
    embedding, else = positions); stats: the solver's figures and the quality of positions
    (handle_error is that of the solver's last iterate); tet_energy: (#T,) per-tet Psi(J);
    problem: the Deformation solved; weights: the blend weights of a learning solve (the rest
    pose first when it is an example), else None."""

    def __init__(self, positions, points, stats, tet_energy, energy_history):
        self.weights = None
        self.positions = positions
        self.points = points
        self.stats = stats
        self.tet_energy = tet_energy
        self.energy_history = energy_history

    @property
    def ok(self):
        """True when positions are a deformation that reached the targets: not cancelled, not
        unreachable, and not stopped by a limit before the handles got there."""
        return self.stats["status"] in _USABLE and self.stats["targets_reached"]

    def __repr__(self):
        s = self.stats
        return (f"DeformResult({s['status']}, {s['iterations']} iterations, volume ratio "
                f"{s['volume_ratio']:.4f}, {s['inverted']} inverted)")


class Deformation:
    """One deformation problem, checked and ready to solve (possibly on another thread).

    anchors: indices of points that stay put. handles: one index array, or a list of them.
    targets: per handle group an (k, 3) array of final positions or a 4x4 affine transform of
    the rest positions (the path then interpolates the transform, so large rotations work).
    handles may be None when tet_scale drives the deformation.
    With an embedding, the indices are those of the embedded points and the cage is deformed
    (free-form deformation). handle_names label the groups in error messages.

    A warm start (start: positions of an earlier solve, e.g. the previous frame's) carries the
    handles on from where they are there: from_transforms gives, per transform group, the
    transform the group already has in start (None: the identity, i.e. the rest pose). Anchors
    stay where start has them.

    volume_stiffness (kappa >= 0, lsd or imr) adds kappa * (log det J)^2 per tet, so that volume
    is kept under axial load too (0: the paper's metric; DEFAULT_VOLUME_STIFFNESS is the value
    to offer). tet_scale: a (#T, 3, 3) array of per-tet target maps U (finite, det > 0, e.g.
    from region_scale): each tet then minimises L(J U^-1), i.e. prefers to grow by U (the
    paper's Sec. 5.1, Fig. 5). With an embedding they are the cage's tets.

    examples: a list of example poses (#V, 3) of the mesh (or cage) makes the solve deformation
    learning (the paper's Sec. 5.4, Eq. 9): the edit then follows the examples' style, and the
    blend weights are solved for with the positions (result.weights; the rest pose is weight 0
    when include_rest, then the examples in order). example_rest: the rest (#V, 3) of another
    mesh with the same tets whose poses the examples are (default: this mesh's own)."""

    def __init__(self, mesh, anchors, handles, targets, metric="lsd", embedding=None, start=None,
                 handle_names=None, from_transforms=None, volume_stiffness=0.0, tet_scale=None,
                 examples=None, example_rest=None, include_rest=True, **options):
        if not isinstance(mesh, TetMesh):
            raise ValueError(f"mesh must be a TetMesh, got {type(mesh).__name__}")
        if embedding is not None and embedding.num_cage_vertices != mesh.num_vertices:
            raise ValueError("the embedding was made for another cage")
        self.mesh, self.embedding, self.metric = mesh, embedding, _metric(metric)
        self.volume_stiffness = _volume_stiffness(volume_stiffness, self.metric)
        self.tet_scale = _tet_scale(tet_scale, mesh)
        self.examples, self.example_rest = _examples(mesh, examples, example_rest)
        self.include_rest = bool(include_rest)
        self.start = mesh.vertices if start is None else _points(start, "start", mesh.num_vertices)
        self.options = _solver_options(options)
        count = embedding.num_points if embedding is not None else mesh.num_vertices
        groups, targets = _handle_groups(handles, targets, self.tet_scale is not None)
        names = (list(handle_names) if handle_names is not None
                 else [f"handle {i}" for i in range(len(groups))])
        if len(names) != len(groups):
            raise ValueError(f"{len(groups)} handle groups but {len(names)} handle names")
        self.handle_names = names
        anchors = _vertex_set([] if anchors is None else anchors, "anchors", count)
        groups = [_vertex_set(g, names[i], count) for i, g in enumerate(groups)]
        _check_disjoint(anchors, groups, names)
        if from_transforms is None:
            from_transforms = [None] * len(groups)
        if len(from_transforms) != len(groups):
            raise ValueError(f"{len(groups)} handle groups but {len(from_transforms)} "
                             "from_transforms")
        self.constraints = _native.Constraints()
        self._held = {}
        if embedding is not None:  # groups that follow one affine map of the cage each
            rigid = [anchors] + [g for g, t in zip(groups, targets) if np.shape(t) == (4, 4)]
            key = tuple(np.asarray(g).tobytes() for g in rigid)
            if key not in embedding._held_cache:
                embedding._held_cache = {key: _held_cage_vertices(embedding, rigid)}
            self._held = dict(zip((id(g) for g in rigid), embedding._held_cache[key]))
        self._add_anchors(anchors)
        # What each group reaches, so that a later solve warm-started from this one can go on.
        self.transforms = []
        self.handle_groups = groups  # the index arrays, and their groups in the constraints
        self._native_groups = []
        for name, group, target, start_transform in zip(names, groups, targets, from_transforms):
            self._native_groups.append(self.constraints.num_groups)
            self.transforms.append(self._add_handle(name, group, target, start_transform))

    def _start_points(self):
        return self.embedding.apply(self.start) if self.embedding is not None else self.start

    def _weighted(self, group):
        """(vertices (k, 4), weights (k, 4), cage vertices held outright, rest of the points) of
        an embedded group: the cage vertices _held_cage_vertices found as single-vertex rows
        (weight 1), then the group's other points as they are embedded."""
        held, points = self._held.get(id(group), (np.zeros(0, np.int32), group))
        vertices, weights = self.embedding.points(points)
        if len(held):
            single = np.zeros((len(held), 4))
            single[:, 0] = 1.0
            vertices = np.concatenate([np.repeat(held[:, None], 4, axis=1), vertices])
            weights = np.concatenate([single, weights])
        return vertices.astype(np.int32), weights, held, points

    def _add_anchors(self, anchors):
        if len(anchors) == 0:
            return
        if self.embedding is None:
            self.constraints.add_anchors(anchors, self.start)
        else:
            vertices, weights, held, points = self._weighted(anchors)
            self.constraints.add_points(vertices, weights, np.concatenate(
                [self.start[held], self._start_points()[points]]))

    def _add_handle(self, name, group, target, start_transform):
        """Adds one handle group; returns its final transform (None for position targets)."""
        target = np.asarray(target, dtype=np.float64)
        if target.shape == (4, 4):  # positions always have 3 columns, so this is a transform
            to = _transform(target, f"the transform of {name}")
            start = (np.eye(4) if start_transform is None
                     else _transform(start_transform, f"the start transform of {name}"))
            if self.embedding is None:
                self.constraints.add_handle_transform(group, to, start)
            else:
                self.constraints.add_points_transform(*self._weighted(group)[:2], to, start)
            return to
        positions = _points(target, f"the targets of {name}", len(group))
        if self.embedding is None:
            self.constraints.add_handle(group, positions)
        else:
            self.constraints.add_points(*self.embedding.points(group), positions)
        return None

    def solve(self, progress=None, cancel=None):
        """Runs the solver (the GIL is released meanwhile). progress(iteration, energy) may
        return False to stop; cancel is a CancelToken another thread may set."""
        r = _native.solve(self.mesh._native, self.constraints, self.start, self.metric,
                          self.options, progress, cancel, self.volume_stiffness, self.tet_scale,
                          self.examples, self.example_rest, self.include_rest)
        if r["status"] == "invalid_input":
            raise ValueError(r["message"])
        return self._result(r)

    def _result(self, r):
        """The DeformResult of a native result dict r (of solve, or of a Session's last run)."""
        # The solver counts the iterations it took to carry the handles all the way (0: never).
        reached = r["reach_iterations"] > 0
        # A shape short of the targets is never handed out as if it were the deformation.
        positions = r["positions"] if reached and r["status"] in _USABLE else self.start
        quality = metrics(self.mesh, positions, self.metric,
                          volume_stiffness=self.volume_stiffness, tet_scale=self.tet_scale)
        stats = {key: r[key] for key in ("status", "message", "iterations", "seconds", "energy",
                                         "handle_error", "reach_iterations", "cg_iterations",
                                         "linear_solver")}
        stats.update({key: quality[key] for key in ("volume_ratio", "stretch", "min_det",
                                                    "max_det", "inverted", "max_energy")})
        stats["targets_reached"] = reached
        points = self.embedding.apply(positions) if self.embedding is not None else positions
        result = DeformResult(positions, points, stats, quality["tet_energy"], r["energy_history"])
        result.problem = self
        if self.examples:
            result.weights = r["weights"]
            stats["weights"] = [float(x) for x in r["weights"]]
        return result


class Session:
    """A Deformation kept bound while its handles move: live editing, scripted rigs.

    The solver's state (constraint system, Hessian pattern, factorization or preconditioner,
    positions, blend weights) is kept between calls. update(targets, seconds) gives the handle
    groups new targets, of the kinds the Deformation has (a 4x4 transform or (k, 3) positions per
    group; None keeps a group's) and iterates for about `seconds` (at least one iteration),
    warm-started from the current positions. positions are flip-free after every call; a target
    too far for one call is reached over several (the continuation), and once done the shape is
    that of a fresh solve of the same targets."""

    def __init__(self, problem):
        if not isinstance(problem, Deformation):
            raise ValueError(f"a Session binds a Deformation, got {type(problem).__name__}")
        self.problem = problem
        self._constraints = _native.Constraints(problem.constraints)
        self._native = _native.Session(problem.mesh._native, self._constraints, problem.start,
                                       problem.metric, problem.options, problem.volume_stiffness,
                                       problem.tet_scale, problem.examples, problem.example_rest,
                                       problem.include_rest)
        self._last = None
        self._points = None

    def set_targets(self, targets):
        """New targets (a list, one per handle group, None to keep it); the handles go on from
        where they are now."""
        p = self.problem
        if not isinstance(targets, (list, tuple)) or len(targets) != len(p.handle_groups):
            raise ValueError(f"{len(p.handle_groups)} handle groups need a list of "
                             f"{len(p.handle_groups)} targets (None keeps one)")
        checked = []
        for name, group, kind, target in zip(p.handle_names, p.handle_groups, p.transforms,
                                             targets):
            if target is None:
                checked.append(None)
            elif kind is not None:  # a transform group: it keeps taking transforms
                checked.append(_transform(target, f"the transform of {name}"))
            else:
                checked.append(_points(target, f"the targets of {name}", len(group)))
        for index, kind, target in zip(p._native_groups, p.transforms, checked):
            if target is None:
                continue
            if kind is not None:
                self._constraints.set_transform(index, target)
            else:
                self._constraints.set_targets(index, target)
        self._native.set_constraints(self._constraints)

    def step(self, seconds=0.025):
        """Iterates for about `seconds` (0: the problem's time_limit_seconds, or until done).
        Returns the run's figures: status, iterations, cg_iterations, seconds, reached (the
        current targets are reached), done (nothing left to do at them), handle_error."""
        seconds = float(seconds)
        if not seconds >= 0.0:
            raise ValueError(f"seconds must be >= 0, got {seconds}")
        r = self._native.run(seconds)
        self._last = r
        self._points = None
        return {"status": r["status"], "iterations": r["iterations"],
                "cg_iterations": r["cg_iterations"], "seconds": r["seconds"],
                "reached": r["reach_iterations"] > 0, "done": self._native.done,
                "handle_error": r["handle_error"]}

    def update(self, targets=None, seconds=0.025):
        """set_targets(targets) unless None, then step(seconds)."""
        if targets is not None:
            self.set_targets(targets)
        return self.step(seconds)

    done = property(lambda self: self._native.done,
                    doc="True when the shape has settled at the current targets")
    positions = property(lambda self: self._native.positions,
                         doc="(#V, 3) current mesh (or cage) positions, flip-free")

    def points(self, out=None):
        """(#P, 3) positions of the points the problem indexes: the embedded points through the
        embedding (into out, a C-contiguous float64 (#P, 3) array, when given), else the mesh's
        own."""
        X = self.positions
        if self.problem.embedding is None:
            if out is not None:
                out[...] = X
                return out
            return X
        return self.problem.embedding.apply(X, out=out)

    def result(self):
        """The DeformResult of the current positions, with the last step's figures (quality
        measured now). ok is False until the current targets are reached."""
        if self._last is None:
            self.step()
        r = dict(self._last, positions=self.positions)
        return self.problem._result(r)


def _examples(mesh, examples, example_rest):
    """(list of example poses, source rest or None) for learning, checked: each (#V, 3) and
    finite, none the rest pose itself and no two the same (a pose given twice, or the rest
    again, leaves its weights undetermined)."""
    if examples is None:
        return [], None
    if not isinstance(examples, (list, tuple)) or len(examples) == 0:
        raise ValueError("examples must be a non-empty list of (#V, 3) poses")
    rest = (mesh.vertices if example_rest is None
            else _points(example_rest, "example_rest", mesh.num_vertices))
    poses = [_points(x, f"example {i}", mesh.num_vertices) for i, x in enumerate(examples)]
    size = float(np.ptp(rest, axis=0).max()) or 1.0
    for i, pose in enumerate(poses):
        if np.abs(pose - rest).max() <= 1e-9 * size:
            raise ValueError(f"example {i} is the rest pose itself: it teaches nothing (the rest "
                             "pose is already an example with include_rest)")
        for j in range(i):
            if np.abs(pose - poses[j]).max() <= 1e-9 * size:
                raise ValueError(f"examples {j} and {i} are the same pose")
    return poses, (None if example_rest is None else rest)


def _held_cage_vertices(embedding, groups, tolerance=1e-8, sample=32):
    """Per group of embedded points that follow one affine map of the cage (anchors, transform
    handles): (cage vertices held outright, the group's other points). Where a cage tet holds
    points of a group whose barycentric coordinates have rank 4, holding those points holds the
    tet's four vertices to the map, and with them every point of the tet: the points of such
    tets become their tets' vertices, fixed outright (exactly the same constraint, without a
    row each for the null-space SVD, whose cost grows with the rows). Vertices two groups would
    hold are left to the rows. Up to `sample` points per tet, spread over its points, decide its
    rank (a subset can only find a lower rank, which keeps the rows)."""
    tets_of, vertices_of = [], []
    for group in groups:
        tets, vertices = _spanned_tets(embedding, np.asarray(group), tolerance, sample)
        tets_of.append(tets)
        vertices_of.append(vertices)
    claims = np.concatenate([np.unique(v) for v in vertices_of]) if groups else np.zeros(0)
    values, counts = np.unique(claims, return_counts=True)
    shared = values[counts > 1]
    result = []
    for group, tets, vertices in zip(groups, tets_of, vertices_of):
        keep = ~np.isin(vertices, shared).any(axis=1)
        tets, vertices = tets[keep], vertices[keep]
        others = np.asarray(group)[~np.isin(embedding.tet[group], tets)]
        result.append((np.unique(vertices).astype(np.int32), others.astype(np.int32)))
    return result


def _spanned_tets(embedding, points, tolerance, sample):
    """(tets, their (m, 4) vertices) of the tets in which `points` have barycentric
    coordinates of rank 4: Gram-Schmidt with pivoting on every tet's rows at once."""
    if len(points) == 0:
        return np.zeros(0, np.int32), np.zeros((0, 4), np.int32)
    tet = embedding.tet[points]
    order = np.argsort(tet, kind="stable")
    tets, first, counts = np.unique(tet[order], return_index=True, return_counts=True)
    slot = np.arange(len(points)) - np.repeat(first, counts)
    step = np.repeat(-(-counts // sample), counts)  # every step-th point: spread over the tet
    used = slot % step == 0
    owner = np.repeat(np.arange(len(tets)), counts)[used]
    rows = np.zeros((len(tets), min(counts.max(), sample), 4))
    rows[owner, (slot // step)[used]] = embedding.bary[points[order[used]]]
    # Rows are comparable only against the same four vertices, in the same order.
    vertices = embedding.vertices[points[order]]
    same = (vertices == vertices[np.repeat(first, counts)]).all(axis=1)
    consistent = np.bincount(np.repeat(np.arange(len(tets)), counts), ~same,
                             minlength=len(tets)) == 0
    rank = np.zeros(len(tets), dtype=np.int32)
    each = np.arange(len(tets))
    for _ in range(4):
        norms = np.linalg.norm(rows, axis=2)
        pick = norms.argmax(axis=1)
        size = norms[each, pick]
        found = size > tolerance
        rank += found
        q = rows[each, pick] / np.where(found, size, 1.0)[:, None]
        q[~found] = 0.0
        rows -= np.einsum("tpk,tk->tp", rows, q)[:, :, None] * q[:, None, :]
    full = (rank == 4) & consistent
    return tets[full], vertices[first[full]]


def _handle_groups(handles, targets, driven=False):
    """(list of index arrays, list of targets): one group unless handles is a list of arrays.
    None is no group when the deformation is driven by tet_scale targets (driven)."""
    if handles is None and driven:
        return [], []
    if handles is None:
        raise ValueError("no handles: give the indices of the points to move (only a "
                         "deformation with tet_scale targets may have none)")
    several = (isinstance(handles, (list, tuple)) and len(handles) > 0
               and all(np.ndim(h) == 1 for h in handles))
    if not several:
        return [handles], [targets]
    if not isinstance(targets, (list, tuple)) or len(targets) != len(handles):
        raise ValueError(f"{len(handles)} handle groups need a list of {len(handles)} targets")
    return list(handles), list(targets)


def _check_disjoint(anchors, groups, names):
    """A point cannot be held by the anchors and moved by a handle, or moved by two handles."""
    sets = [("the anchors", anchors)] + list(zip(names, groups))
    for i, (name_a, a) in enumerate(sets):
        if len(a) == 0 and i > 0:
            raise ValueError(f"{name_a} has no vertices")
        for name_b, b in sets[i + 1:]:
            both = np.intersect1d(a, b)
            if len(both):
                raise ValueError(f"{len(both)} vertices are in both {name_a} and {name_b} "
                                 f"(e.g. vertex {int(both[0])}): a vertex cannot be held and moved "
                                 "at once, remove it from one of them")


def _solver_options(options):
    native = _native.SolverOptions()
    for name, value in options.items():
        if name not in _OPTION_NAMES:
            raise ValueError(f"unknown solver option {name!r}; known: {', '.join(_OPTION_NAMES)}")
        try:
            setattr(native, name, value)
        except TypeError:
            raise ValueError(f"solver option {name}={value!r} has the wrong type") from None
    if native.max_iterations < 1 or not 0 < native.flip_safety <= 1:
        raise ValueError("max_iterations must be >= 1 and 0 < flip_safety <= 1")
    return native


def deform(mesh, anchors, handles, targets, metric="lsd", *, embedding=None, start=None,
           progress=None, cancel=None, volume_stiffness=0.0, tet_scale=None, **options):
    """Deforms mesh so that the anchors stay and the handles reach their targets, minimising
    the distortion `metric` ("lsd" the paper's least scaling distortion, "imr", "arap",
    "stretch") without inverting any tet. See Deformation for the arguments (volume_stiffness:
    the volume term; tet_scale: per-tet scale/shear targets); options are SolverOptions fields
    (mode="newton"|"paper", max_iterations, gradient_tolerance, ...). Returns a DeformResult;
    check result.ok or result.stats["status"]."""
    problem = Deformation(mesh, anchors, handles, targets, metric, embedding=embedding,
                          start=start, volume_stiffness=volume_stiffness, tet_scale=tet_scale,
                          **options)
    return problem.solve(progress=progress, cancel=cancel)


def metrics(mesh, positions, metric="lsd", *, volume_stiffness=0.0, tet_scale=None):
    """Quality of positions (#V, 3): volume_ratio, stretch, min_det, max_det, inverted, energy,
    max_energy and tet_energy (#T,) of the metric. The energies are those a Deformation with the
    same volume_stiffness and tet_scale minimises (Psi(J U^-1) + kappa (log det J)^2); volume,
    stretch and det are of J itself."""
    if not isinstance(mesh, TetMesh):
        raise ValueError(f"mesh must be a TetMesh, got {type(mesh).__name__}")
    X = _points(positions, "positions", mesh.num_vertices)
    metric = _metric(metric)
    return _native.compute_metrics(mesh._native, X, metric,
                                   _volume_stiffness(volume_stiffness, metric),
                                   _tet_scale(tet_scale, mesh))


def region_scale(mesh, vertex_weights, scale, frame=None):
    """Per-tet scale targets (#T, 3, 3) for tet_scale: a region that prefers to grow by `scale`.

    vertex_weights (#V,) in [0, 1] on the tet mesh's (or cage's) vertices mark the region: for a
    vertex group painted on the object, regions.tet_vertex_weights(mesh, weights, embedding)
    carries it to every tet vertex. scale is one factor (isotropic) or three (s1, s2, s3) > 0
    along the columns of frame (a 3x3 rotation, default the identity: the mesh's axes). A tet's weight w is the mean of its four vertices'
    weights, and its target is U(w) = R diag(s1^w, s2^w, s3^w) R^T: the identity at w = 0, the
    full scale at w = 1, and in between the scale interpolated geometrically (in log space), so
    that half a weight grows a tet by sqrt(s), not by (1 + s) / 2."""
    if not isinstance(mesh, TetMesh):
        raise ValueError(f"mesh must be a TetMesh, got {type(mesh).__name__}")
    w = np.asarray(vertex_weights, dtype=np.float64)
    if w.shape != (mesh.num_vertices,):
        raise ValueError(f"vertex_weights must have {mesh.num_vertices} values, got shape "
                         f"{w.shape}")
    if not (np.isfinite(w).all() and w.min() >= 0.0 and w.max() <= 1.0):
        raise ValueError("vertex_weights must be finite and in [0, 1]")
    s = np.asarray(scale, dtype=np.float64)
    s = np.full(3, float(s)) if s.ndim == 0 else s
    if s.shape != (3,) or not (np.isfinite(s).all() and (s > 0.0).all()):
        raise ValueError(f"scale must be one or three finite numbers > 0, got {scale!r}")
    R = np.eye(3) if frame is None else np.asarray(frame, dtype=np.float64)
    rotation = (R.shape == (3, 3) and np.isfinite(R).all()
                and np.allclose(R.T @ R, np.eye(3), atol=1e-6) and np.linalg.det(R) > 0.0)
    if not rotation:
        raise ValueError("frame must be a 3x3 rotation (orthonormal, det +1)")
    tet_w = w[mesh.tets].mean(axis=1)                       # (#T,)
    D = np.exp(tet_w[:, None] * np.log(s)[None, :])         # (#T, 3): s^w
    return np.ascontiguousarray(np.einsum("ij,tj,kj->tik", R, D, R))


def vertex_distortion(mesh, tet_energy, metric="lsd", embedding=None):
    """Per-point distortion >= 0: the excess of Psi over its rest value Psi(I), averaged over a
    vertex's tets by volume, or that of the containing tet for embedded points. Inverted tets
    (infinite Psi) count as the worst finite value."""
    energy = np.asarray(tet_energy, dtype=np.float64)
    if energy.shape != (mesh.num_tets,):
        raise ValueError(f"tet_energy must have {mesh.num_tets} values, got shape {energy.shape}")
    excess = energy - _native.energy_value(_metric(metric), np.eye(3))
    finite = np.isfinite(excess)
    worst = excess[finite].max() if finite.any() else 1.0
    excess = np.clip(np.where(finite, excess, worst), 0.0, None)
    if embedding is not None:
        return excess[embedding.tet]
    weights = np.repeat(mesh.tet_volumes, 4)
    tets = np.ravel(mesh.tets)
    total = np.bincount(tets, weights * np.repeat(excess, 4), minlength=mesh.num_vertices)
    volume = np.bincount(tets, weights, minlength=mesh.num_vertices)
    return np.divide(total, volume, out=np.zeros_like(total), where=volume > 0)


# --- applications: compatible states and interpolation (Sec. 5.2) -------------------------

# Options of the untangler (compatible_state, fit_cage) besides the solver's.
_UNTANGLE_OPTIONS = ("max_outer", "max_inner")


class CompatibleState:
    """A tet state compatible with a mesh or cage: positions (#V, 3) flip-free; stats: status,
    iterations, seconds, inverted, min_det, message (and residual for a cage fit); residual:
    (#P, 3) targets minus the fitted embedded points (cage fit), else None."""

    def __init__(self, positions, stats, residual=None):
        self.positions = positions
        self.stats = stats
        self.residual = residual

    def __repr__(self):
        return f"CompatibleState({self.stats['status']}, {self.stats['inverted']} inverted)"


class MorphResult:
    """samples: the sample value of each position (ascending: those asked for and, with a
    crossfade tolerance, the states between them and the samples inserted); positions: one
    (#V, 3) array per sample reached; stats: one dict per sample (status, iterations, seconds,
    inverted, min_det, volume, energy); crossfade: the worst figures over the gaps between
    neighbouring samples, their linear crossfade at the middle against the blend solved there
    (tet: largest relative tet volume error, volume: relative whole-volume error, inverted:
    tets the crossfade inverts, checks: middles solved, met: every gap within the tolerance),
    None without a tolerance; status and message of the whole sequence ("converged" when every
    sample was reached); total_seconds."""

    def __init__(self, samples, positions, stats, crossfade, status, message, total_seconds):
        self.samples = samples
        self.positions = positions
        self.stats = stats
        self.crossfade = crossfade
        self.status = status
        self.message = message
        self.total_seconds = total_seconds

    @property
    def ok(self):
        return self.status == "converged"

    def __repr__(self):
        return (f"MorphResult({self.status}, {len(self.positions)} samples, "
                f"{self.total_seconds:.3f} s)")


def _split_options(options, names):
    """(options named in names, the rest)."""
    own = {k: options.pop(k) for k in list(options) if k in names}
    return own, options


def _untangle_options(own):
    """The untangler's caps (native UntangleOptions' defaults unless given): it stops on its own
    when every tet is positive or it stops improving; these only bound a run still improving."""
    values = {"max_outer": 10000, "max_inner": 1000}
    for name, value in own.items():
        if not isinstance(value, (int, np.integer)) or value < 1:
            raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
        values[name] = int(value)
    return values


def _barrier_metric(metric):
    _metric(metric)
    if metric not in ("lsd", "imr"):
        raise ValueError(f"metric {metric!r} has no barrier: a flip-free state needs lsd or imr")
    return metric


def _states(mesh, states, name="states"):
    """The states as checked (#V, 3) arrays, each flip-free on the tets of mesh."""
    if not isinstance(mesh, TetMesh):
        raise ValueError(f"mesh must be a TetMesh, got {type(mesh).__name__}")
    if not isinstance(states, (list, tuple)) or len(states) < 1:
        raise ValueError(f"{name} must be a list of (#V, 3) arrays")
    checked = []
    for k, state in enumerate(states):
        X = _points(state, f"state {k}", mesh.num_vertices)
        q = _native.compute_metrics(mesh._native, X, "stretch")
        if q["inverted"]:
            bad = int(np.argmax(np.isinf(_native.compute_metrics(mesh._native, X, "lsd")
                                         ["tet_energy"])))
            raise ValueError(f"state {k} is not flip-free on the mesh's tets: {q['inverted']} "
                             f"inverted or flat tets (first: tet {bad})")
        checked.append(X)
    return checked


def _anchors(mesh, anchors, states):
    if anchors is None:
        return np.zeros(0, dtype=np.int32)
    idx = _vertex_set(anchors, "anchors", mesh.num_vertices)
    if len(idx):
        P = states[0][idx]
        s = np.linalg.svd(P - P.mean(axis=0), compute_uv=False) if len(idx) >= 3 else [1, 0]
        if len(idx) < 3 or s[1] <= 1e-9 * max(s[0], 1e-300):
            raise ValueError("anchors must hold at least three non-collinear vertices to fix the "
                             "rigid motion (or give none: each result is then aligned rigidly "
                             "to the blend of the states)")
    return idx


def _sample_stats(mesh, positions, r, metric):
    q = metrics(mesh, positions, metric)
    return {"status": r["status"], "message": r["message"], "iterations": r["iterations"],
            "seconds": r["seconds"], "energy": r["energy"], "inverted": q["inverted"],
            "min_det": q["min_det"], "volume": q["volume_ratio"] * mesh.volume}


def compatible_state(mesh, surface_targets, metric="lsd", **options):
    """The tet state M_1 of a mesh bind: the first mesh.num_surface_vertices vertices at
    surface_targets (num_surface_vertices, 3), e.g. a shape key or another object with the same
    vertices and faces; the interior untangled from the rest positions (Garanzha et al. 2021)
    and then minimised under `metric` with the surface held, so parts may turn by any angle.
    The untangler runs while it makes progress (fewer inverted tets, a larger min det J) and
    stops when it stagnates. options: solver options (max_iterations, ...) and the untangler's
    caps max_outer (eps updates) and max_inner (L-BFGS iterations per eps).

    Raises ValueError when no flip-free interior is found, saying what was found: a target
    surface inside out (mirrored: it encloses a negative volume; refused before untangling),
    tets with all four vertices on the surface that the target inverts (no interior vertex can
    fix them: the mesh needs interior vertices there; the error's held_tets lists them), or that
    the untangler stopped and why; and where the target surface intersects itself, if it does.
    The error's target_problem is "inside out", "self-intersecting" or "none"."""
    if not isinstance(mesh, TetMesh):
        raise ValueError(f"mesh must be a TetMesh, got {type(mesh).__name__}")
    n = mesh.num_surface_vertices
    if n < 1:
        raise ValueError("the mesh has no surface vertices (a cage?): use fit_cage")
    targets = _points(surface_targets, "surface_targets", n)
    own, rest = _split_options(dict(options), _UNTANGLE_OPTIONS)
    untangle = _untangle_options(own)
    native = _solver_options(rest)
    r = _native.compatible_state(mesh._native, list(range(n)), targets, _barrier_metric(metric),
                                 native, untangle["max_outer"], untangle["max_inner"])
    if not r["ok"]:
        error = ValueError(f"compatible_state: {r['message']}")
        error.held_tets = np.asarray(r["held_inverted"], dtype=np.int32)
        error.target_problem = r["target_problem"]
        raise error
    q = metrics(mesh, r["positions"], metric)
    stats = {"status": r["status"], "iterations": r["iterations"], "seconds": r["seconds"],
             "inverted": q["inverted"], "min_det": q["min_det"], "message": r["message"],
             "untangle_stop": r["untangle_stop"]}
    return CompatibleState(r["positions"], stats)


def fit_cage(cage, embedding, targets, metric="lsd", data_weight=1e4, **options):
    """Cage positions fitted flip-free to a target shape given as targets (#P, 3) of the
    embedded points: the untangler's energy plus a least-squares data term of weight
    data_weight (relative to the bounding-box diagonal). The fit is soft: .residual (#P, 3) is
    targets - embedding.apply(positions) and stats["residual"] its largest norm, for the caller
    to blend in (exact at t = 1). options: max_outer, max_inner."""
    if not isinstance(cage, TetMesh):
        raise ValueError(f"cage must be a TetMesh, got {type(cage).__name__}")
    if not isinstance(embedding, Embedding) or embedding.num_cage_vertices != cage.num_vertices:
        raise ValueError("embedding must be an Embedding made for this cage")
    Y = _points(targets, "targets", embedding.num_points)
    if not (np.isfinite(data_weight) and data_weight > 0):
        raise ValueError(f"data_weight must be > 0, got {data_weight!r}")
    own, rest = _split_options(dict(options), _UNTANGLE_OPTIONS)
    if rest:
        raise ValueError(f"unknown fit_cage options: {', '.join(rest)}")
    untangle = _untangle_options(own)
    r = _native.fit_cage(cage._native, embedding.vertices, embedding.bary, Y,
                         _barrier_metric(metric), float(data_weight), untangle["max_outer"],
                         untangle["max_inner"])
    if not r["ok"]:
        raise ValueError(f"fit_cage: {r['message']}")
    q = metrics(cage, r["positions"], metric)
    stats = {"status": r["status"], "iterations": r["iterations"], "seconds": r["seconds"],
             "inverted": q["inverted"], "min_det": q["min_det"], "message": r["message"],
             "residual": r["max_residual"]}
    return CompatibleState(r["positions"], stats, r["residual"])


def interpolate(mesh, states, weights, start=None, anchors=None, metric="lsd", cancel=None,
                volume_stiffness=0.0, **options):
    """One K-way blend of flip-free states (a list of K (#V, 3) arrays over mesh's tets) with
    weights (K,) >= 0: minimises sum_k w_k E_k (Eq. 6 for K = 2) from start (default: the state
    of largest weight). Anchors go to the blend of their positions in the states; without
    anchors the result is aligned rigidly to the blend sum_k w_k M_k. volume_stiffness adds
    kappa (log det J)^2 to every term (lsd and imr only). Returns a DeformResult."""
    states = _states(mesh, states)
    w = np.asarray(weights, dtype=np.float64).ravel()
    if w.shape != (len(states),) or not np.isfinite(w).all() or (w < 0).any() or w.sum() <= 0:
        raise ValueError(f"weights must be {len(states)} finite values >= 0, not all zero")
    X0 = states[int(np.argmax(w))] if start is None else _points(start, "start", mesh.num_vertices)
    idx = _anchors(mesh, anchors, states)
    kappa = _volume_stiffness(volume_stiffness, _metric(metric))
    r = _native.interpolate(mesh._native, states, w.tolist(), X0, idx.tolist(), metric, kappa,
                            _solver_options(options), cancel)
    if r["status"] == "invalid_input":
        raise ValueError(r["message"])
    stats = _sample_stats(mesh, r["positions"], r, metric)
    quality = metrics(mesh, r["positions"], metric)
    stats.update({key: quality[key] for key in ("volume_ratio", "stretch", "max_det",
                                                "max_energy")})
    stats["targets_reached"] = r["reach_iterations"] > 0
    return DeformResult(r["positions"], r["positions"], stats, quality["tet_energy"],
                        r["energy_history"])


def morph_sequence(mesh, states, samples, anchors=None, progress=None, cancel=None,
                   metric="lsd", predictor=True, volume_stiffness=0.0, crossfade_tolerance=0.0,
                   max_samples=1025, **options):
    """The morph through a chain of flip-free states M_0..M_{K-1} (a list of (#V, 3) arrays over
    mesh's tets) at sorted samples in [0, K-1]: sample s in segment i = floor(s) blends states i
    and i+1 with t = s - i (Eq. 6); integer samples are the states exactly. Each sample starts
    from the one before (predicted by extrapolation, cut at the flip bound). Without anchors
    each sample is placed by the least rigid motion from the one before, plus its share of the
    rigid motion that meets the next state. With crossfade_tolerance > 0 (e.g. 0.01) the states
    between the first and last sample become samples too, and every gap whose linear crossfade
    (what shape keys play) misses the blend solved at its middle by more than the tolerance
    (an inverted tet, a tet's or the whole volume) gets that blend as a new sample, worst
    first, up to max_samples samples in all (result.crossfade says what was met).
    progress(i, n) after each solve may return False to stop. A sample that cannot be reached
    flip-free ends the sequence with a status naming it; the samples before it are kept.
    options: solver options. Returns MorphResult."""
    states = _states(mesh, states)
    if len(states) < 2:
        raise ValueError("a morph needs at least two states")
    s = np.asarray(samples, dtype=np.float64).ravel()
    if s.size == 0 or not np.isfinite(s).all():
        raise ValueError("samples must be a non-empty list of finite values")
    if s.min() < 0 or s.max() > len(states) - 1:
        raise ValueError(f"samples must lie in [0, {len(states) - 1}], got {s.min()}..{s.max()}")
    if (np.diff(s) <= 0).any():
        raise ValueError(f"samples must be strictly increasing (sample "
                         f"{int(np.argmax(np.diff(s) <= 0)) + 1})")
    idx = _anchors(mesh, anchors, states)
    kappa = _volume_stiffness(volume_stiffness, _metric(metric))
    tolerance = float(crossfade_tolerance)
    if not (np.isfinite(tolerance) and tolerance >= 0):
        raise ValueError(f"crossfade_tolerance must be a finite number >= 0, got "
                         f"{crossfade_tolerance!r}")
    if not isinstance(max_samples, (int, np.integer)) or max_samples < 2:
        raise ValueError(f"max_samples must be an integer >= 2, got {max_samples!r}")
    r = _native.morph_sequence(mesh._native, states, s.tolist(), idx.tolist(), metric, kappa,
                               _solver_options(options), bool(predictor), tolerance,
                               int(max_samples), progress, cancel)
    positions = [sample["positions"] for sample in r["samples"]]
    stats = [_sample_stats(mesh, X, sample, metric) for X, sample in zip(positions, r["samples"])]
    crossfade = r["crossfade"] if tolerance > 0 else None
    return MorphResult(np.asarray(r["values"]), positions, stats, crossfade, r["status"],
                       r["message"], r["total_seconds"])


# --- applications: deformation transfer (Sec. 5.3, Eq. 7) ---------------------------------

def deformation_gradients(mesh, deformed):
    """(#T, 3, 3) per-tet G = A(deformed) A(rest)^-1 of a flip-free deformed state (#V, 3)."""
    if not isinstance(mesh, TetMesh):
        raise ValueError(f"mesh must be a TetMesh, got {type(mesh).__name__}")
    X = _points(deformed, "deformed", mesh.num_vertices)
    try:
        return _native.deformation_gradients(mesh._native, X)
    except ValueError as error:
        raise ValueError(f"deformation_gradients: {error}") from None


def _edge_matrices(X, tets):
    """(#T, 3, 3) edge matrices [x1 - x0, x2 - x0, x3 - x0] (as columns) of tets in X."""
    return np.stack([X[tets[:, k]] - X[tets[:, 0]] for k in (1, 2, 3)], axis=2)


def _overlap_gradients(source, source_deformed, target, G):
    """(per-target-tet gradients, the target's rest vertices moved (#V, 3), how many target tets
    reach outside the source): the target's rest vertices follow the source's deformation
    through their embedding in the source's rest tets, and each target tet takes the gradient of
    that map over the whole tet. (Sampling G at target centroids instead lost 16 of 90 degrees
    of a bend on a differently tetrahedralized bar: a point sample misses how the source's strain
    varies across the target tet.) Where the extrapolated map flattens or inverts a tet, the
    source tet nearest its centroid gives G."""
    placed = embed(source, target.vertices)
    moved = placed.apply(source_deformed)
    A = _edge_matrices(target.vertices, target.tets)
    H = _edge_matrices(moved, target.tets) @ np.linalg.inv(A)
    outside = (placed.bary < -1e-9).any(axis=1)
    reaching_out = outside[target.tets].any(axis=1)
    bad = ~(np.linalg.det(H) > 1e-9)
    if bad.any():
        centroids = target.vertices[target.tets[bad]].mean(axis=1)
        H[bad] = G[embed(source, centroids).tet]
    return np.ascontiguousarray(H), moved, int(reaching_out.sum())


def transfer(source, source_deformed, target, anchors=None, correspondence="compatible",
             metric="lsd", cancel=None, max_step_degrees=90.0, **options):
    """Deformation transfer (Eq. 7): the deformed target whose tets take the source's per-tet
    deformation gradients, under `metric`, from the target's rest.

    source: TetMesh (rest) and source_deformed (#Vs, 3), its flip-free deformed state; target:
    TetMesh. correspondence "compatible": the two share their tets (the paper's case, e.g. a
    target made from the source's tets by compatible_state); "overlap": any two meshes whose
    rest shapes overlap in one space; the target's vertices follow the source's deformation
    through their embedding in the source's tets, and each target tet takes the gradient of that
    map (stats["unmatched"] counts the target tets reaching outside the source, where it is
    extrapolated). anchors:
    target vertices kept at rest; without them the result is moved rigidly onto where the
    source's deformation carries the target's rest vertices (compatible: each by its source
    vertex's displacement; overlap: through the embedding), each vertex's misfit relative to
    how far it is carried, so what the source leaves in place stays in place. The gradients are
    followed from the identity in steps of at most max_step_degrees of rotation. Returns a
    DeformResult (stats as deform's, plus unmatched and steps)."""
    for name, mesh in (("source", source), ("target", target)):
        if not isinstance(mesh, TetMesh):
            raise ValueError(f"{name} must be a TetMesh, got {type(mesh).__name__}")
    G = deformation_gradients(source, source_deformed)
    unmatched = 0
    if correspondence == "compatible":
        if source.num_tets != target.num_tets or source.num_vertices != target.num_vertices \
                or not np.array_equal(np.sort(source.tets, axis=1), np.sort(target.tets, axis=1)):
            raise ValueError("compatible transfer needs the same tets in source and target "
                             f"({source.num_tets} and {target.num_tets} tets): make the target's "
                             "tets with compatible_state, or use correspondence='overlap'")
        moved = target.vertices + (np.asarray(source_deformed, dtype=np.float64) -
                                   source.vertices)
    elif correspondence == "overlap":
        G, moved, unmatched = _overlap_gradients(source, source_deformed, target, G)
    else:
        raise ValueError(f"unknown correspondence {correspondence!r}: choose compatible or "
                         "overlap")
    if not (np.isfinite(max_step_degrees) and max_step_degrees > 0):
        raise ValueError(f"max_step_degrees must be > 0, got {max_step_degrees!r}")
    idx = np.zeros(0, dtype=np.int32) if anchors is None else \
        _vertex_set(anchors, "anchors", target.num_vertices)
    r = _native.transfer(target._native, np.ascontiguousarray(G), idx, moved,
                         _metric(metric), float(max_step_degrees), _solver_options(options),
                         cancel)
    if r["status"] == "invalid_input":
        raise ValueError(r["message"])
    quality = metrics(target, r["positions"], metric)
    stats = {key: r[key] for key in ("status", "message", "iterations", "seconds", "energy",
                                     "cg_iterations", "linear_solver")}
    stats.update({key: quality[key] for key in ("volume_ratio", "stretch", "min_det",
                                                "max_det", "inverted", "max_energy")})
    stats.update(unmatched=int(unmatched), targets_reached=True, handle_error=0.0)
    usable = r["status"] in _USABLE
    positions = r["positions"] if usable else target.vertices
    return DeformResult(positions, positions, stats, quality["tet_energy"], r["energy_history"])


def rigid_fit(points, reference, weights=None):
    """The 4x4 rigid motion that best moves points (#P, 3) onto reference (#P, 3) in the least
    squares sense (Kabsch), point i weighted by weights[i] (#P values > 0; default all 1): how a
    part of a result was placed, apart from how it changed shape."""
    P = _points(points, "points")
    Q = _points(reference, "reference", len(P))
    w = np.ones(len(P)) if weights is None else np.asarray(weights, dtype=np.float64).ravel()
    if len(P) == 0:
        raise ValueError("rigid_fit needs at least one point")
    if w.shape != (len(P),) or not (np.isfinite(w).all() and (w > 0).all()):
        raise ValueError(f"weights must be {len(P)} finite values > 0")
    return _native.rigid_fit(P, Q, w.tolist())


# --- the deformation learning baseline: MeshIK (Sumner et al. 2005) ------------------------

def meshik(mesh, examples, fixed_vertices, fixed_positions, include_rest=True, linear=False,
           max_iterations=100, tolerance=1e-12, start_weights=None):
    """MeshIK (Sumner, Zwicker, Gotsman, Popovic 2005) on tets, the comparison of the paper's
    deformation learning (Figs. 8-10): the positions and example weights w minimising
    sum_e |e| ||A(y_e) A(x_e)^-1 - T_e(w)||^2 / sum |e| with the fixed vertices at
    fixed_positions, T_e(w) = exp(sum w_i log R_ie) sum w_i S_ie from the polar factors of the
    examples' gradients (linear=True: sum w_i G_ie). examples: a list of flip-free (#V, 3)
    states over mesh's tets; include_rest adds the rest pose (G = I) as the first weight.
    Gauss-Newton starts from start_weights (one per weight; None: the rest pose's weight 1, or
    1/n each without it); E is not convex in the weights, so a start near the expected blend
    (e.g. the previous edit's) avoids the local minima of parts turned by more than 180 degrees.
    Nothing prevents inverted tets; they are counted. Returns a dict: positions (#V, 3),
    weights, iterations, energy, energy_history, inverted, status, message, seconds."""
    examples = _states(mesh, examples, "examples")
    fixed = _vertex_set(fixed_vertices, "fixed_vertices", mesh.num_vertices)
    if len(fixed) == 0:
        raise ValueError("fixed_vertices must hold at least one vertex: without one the result "
                         "is free to translate")
    targets = _points(fixed_positions, "fixed_positions", len(fixed))
    if not isinstance(max_iterations, (int, np.integer)) or max_iterations < 1:
        raise ValueError(f"max_iterations must be an integer >= 1, got {max_iterations!r}")
    if not (np.isfinite(tolerance) and tolerance >= 0):
        raise ValueError(f"tolerance must be a finite number >= 0, got {tolerance!r}")
    count = len(examples) + bool(include_rest)
    w0 = [] if start_weights is None else np.asarray(start_weights, dtype=np.float64).ravel()
    if start_weights is not None and (w0.shape != (count,) or not np.isfinite(w0).all()):
        raise ValueError(f"start_weights must be {count} finite values (one per example"
                         f"{', the rest pose first' if include_rest else ''})")
    try:
        r = _native.meshik(mesh._native, examples, fixed.tolist(), targets, bool(include_rest),
                           bool(linear), int(max_iterations), float(tolerance), list(w0))
    except ValueError as error:
        raise ValueError(f"meshik: {error}") from None
    r["weights"] = np.asarray(r["weights"], dtype=np.float64)
    r["energy_history"] = np.asarray(r["energy_history"], dtype=np.float64)
    return r
