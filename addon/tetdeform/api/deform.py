"""Deformation: one problem (anchors, handles, targets, terms) checked and solved; its result,
metrics, the per-tet scale targets of a region and the per-vertex distortion."""
import dataclasses

import numpy as np

from . import learning
from . import validate as check
from .loader import native
from .mesh import TetMesh


# The volume_stiffness to offer when volume matters: the bar's +-37.5% stretch keeps its volume
# within about 2% with it, bends and twists within 0.1% (README, "Volume"). 0 is the paper's LSD.
DEFAULT_VOLUME_STIFFNESS = float(native.DEFAULT_VOLUME_STIFFNESS)


CancelToken = native.CancelToken


@dataclasses.dataclass(eq=False)  # results hold arrays: compared by identity, as before
class DeformResult:
    """positions: (#V, 3) mesh (or cage) positions, the start positions unless ok; points: the
    positions of the points the anchors and handles index (the embedded points under an
    embedding, else = positions); stats: the solver's figures and the quality of positions
    (handle_error is that of the solver's last iterate); tet_energy: (#T,) per-tet Psi(J);
    problem: the Deformation solved; weights: the blend weights of a learning solve (the rest
    pose first when it is an example), else None."""

    positions: np.ndarray
    points: np.ndarray
    stats: dict
    tet_energy: np.ndarray
    energy_history: list
    weights: np.ndarray = None
    problem: object = None

    @property
    def ok(self):
        """True when positions are a deformation that reached the targets: not cancelled, not
        unreachable, and not stopped by a limit before the handles got there."""
        return self.stats["status"] in check.USABLE and self.stats["targets_reached"]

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
        self.mesh, self.embedding, self.metric = mesh, embedding, check.metric(metric)
        self.volume_stiffness = check.volume_stiffness(volume_stiffness, self.metric)
        self.tet_scale = check.tet_scale(tet_scale, mesh)
        self.examples, self.example_rest = learning.example_poses(mesh, examples, example_rest)
        self.include_rest = bool(include_rest)
        self.start = (mesh.vertices if start is None
                      else check.points(start, "start", mesh.num_vertices))
        self.options = check.solver_options(options)
        count = embedding.num_points if embedding is not None else mesh.num_vertices
        groups, targets = _handle_groups(handles, targets, self.tet_scale is not None)
        names = (list(handle_names) if handle_names is not None
                 else [f"handle {i}" for i in range(len(groups))])
        if len(names) != len(groups):
            raise ValueError(f"{len(groups)} handle groups but {len(names)} handle names")
        self.handle_names = names
        anchors = check.vertex_set([] if anchors is None else anchors, "anchors", count)
        groups = [check.vertex_set(g, names[i], count) for i, g in enumerate(groups)]
        _check_disjoint(anchors, groups, names)
        if from_transforms is None:
            from_transforms = [None] * len(groups)
        if len(from_transforms) != len(groups):
            raise ValueError(f"{len(groups)} handle groups but {len(from_transforms)} "
                             "from_transforms")
        self.constraints = native.Constraints()
        self._held = {}
        if embedding is not None:  # groups that follow one affine map of the cage each
            rigid = [anchors] + [g for g, t in zip(groups, targets) if np.shape(t) == (4, 4)]
            key = tuple(np.asarray(g).tobytes() for g in rigid)
            if key not in embedding.held_cache:
                embedding.held_cache = {key: held_cage_vertices(embedding, rigid)}
            self._held = dict(zip((id(g) for g in rigid), embedding.held_cache[key]))
        if embedding is not None:
            # The points the rows hold stay on the linear map their rows meet.
            held = np.concatenate([anchors] + groups).astype(np.int64)
            self.embedding = embedding.smoothed(mesh, np.unique(embedding.vertices[held]))
        self._add_anchors(anchors)
        # What each group reaches, so that a later solve warm-started from this one can go on.
        self.transforms = []
        self.handle_groups = groups  # the index arrays, and their groups in the constraints
        self.native_groups = []
        for name, group, target, start_transform in zip(names, groups, targets, from_transforms):
            self.native_groups.append(self.constraints.num_groups)
            self.transforms.append(self._add_handle(name, group, target, start_transform))

    def _start_points(self):
        return self.embedding.apply(self.start) if self.embedding is not None else self.start

    def _weighted(self, group):
        """(vertices (k, 4), weights (k, 4), cage vertices held outright, rest of the points) of
        an embedded group: the cage vertices held_cage_vertices found as single-vertex rows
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
            to = check.transform(target, f"the transform of {name}")
            start = (np.eye(4) if start_transform is None
                     else check.transform(start_transform, f"the start transform of {name}"))
            if self.embedding is None:
                self.constraints.add_handle_transform(group, to, start)
            else:
                self.constraints.add_points_transform(*self._weighted(group)[:2], to, start)
            return to
        positions = check.points(target, f"the targets of {name}", len(group))
        if self.embedding is None:
            self.constraints.add_handle(group, positions)
        else:
            self.constraints.add_points(*self.embedding.points(group), positions)
        return None

    def solve(self, progress=None, cancel=None):
        """Runs the solver (the GIL is released meanwhile). progress(iteration, energy) may
        return False to stop; cancel is a CancelToken another thread may set."""
        r = native.solve(self.mesh.native, self.constraints, self.start, self.metric,
                         self.options, progress, cancel, self.volume_stiffness, self.tet_scale,
                         self.examples, self.example_rest, self.include_rest)
        if r["status"] == "invalid_input":
            raise ValueError(r["message"])
        return self.result_of(r)

    def result_of(self, r):
        """The DeformResult of a native result dict r (of solve, or of a Session's last run)."""
        # The solver counts the iterations it took to carry the handles all the way (0: never).
        reached = r["reach_iterations"] > 0
        # A shape short of the targets is never handed out as if it were the deformation.
        positions = r["positions"] if reached and r["status"] in check.USABLE else self.start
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


def held_cage_vertices(embedding, groups, tolerance=1e-8, sample=32):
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
    X = check.points(positions, "positions", mesh.num_vertices)
    metric = check.metric(metric)
    return native.compute_metrics(mesh.native, X, metric,
                                  check.volume_stiffness(volume_stiffness, metric),
                                  check.tet_scale(tet_scale, mesh))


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
    excess = energy - native.energy_value(check.metric(metric), np.eye(3))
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
