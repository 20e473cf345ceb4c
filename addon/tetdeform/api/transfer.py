"""Deformation transfer (the paper's Sec. 5.3, Eq. 7), and the rigid fit that places a result."""
import numpy as np

from . import validate as check
from .deform import DeformResult, metrics
from .embedding import embed
from .loader import native
from .mesh import TetMesh


def deformation_gradients(mesh, deformed):
    """(#T, 3, 3) per-tet G = A(deformed) A(rest)^-1 of a flip-free deformed state (#V, 3)."""
    if not isinstance(mesh, TetMesh):
        raise ValueError(f"mesh must be a TetMesh, got {type(mesh).__name__}")
    X = check.points(deformed, "deformed", mesh.num_vertices)
    try:
        return native.deformation_gradients(mesh.native, X)
    except ValueError as error:
        raise ValueError(f"deformation_gradients: {error}") from None


def _edge_matrices(X, tets):
    """(#T, 3, 3) edge matrices [x1 - x0, x2 - x0, x3 - x0] (as columns) of tets in X."""
    return np.stack([X[tets[:, k]] - X[tets[:, 0]] for k in (1, 2, 3)], axis=2)


def _triangle_distance(p, a, b, c):
    """Distances (...) from points p to the triangles (a, b, c), arrays broadcasting to (..., 3):
    to the foot on the plane when it falls inside, else to the nearest of the three edges."""
    def dot(u, v):
        return (u * v).sum(axis=-1)

    n = np.cross(b - a, c - a)
    foot = p - (dot(p - a, n) / dot(n, n))[..., None] * n
    inside = ((dot(np.cross(b - a, foot - a), n) >= 0) & (dot(np.cross(c - b, foot - b), n) >= 0)
              & (dot(np.cross(a - c, foot - c), n) >= 0))
    edges = []
    for u, v in ((a, b), (b, c), (c, a)):
        t = np.clip(dot(p - u, v - u) / dot(v - u, v - u), 0.0, 1.0)[..., None]
        edges.append(np.linalg.norm(p - u - t * (v - u), axis=-1))
    return np.where(inside, np.linalg.norm(p - foot, axis=-1), np.minimum.reduce(edges))


def _outside_distance(source, placed, points):
    """How far the farthest of points (#P, 3), embedded in source as placed, lies outside the
    source: the distance to its nearest tet (the owner of the nearest boundary triangle)."""
    out = np.flatnonzero((placed.bary < -1e-9).any(axis=1))
    if len(out) == 0:
        return 0.0
    corners = source.vertices[placed.vertices[out]]  # (k, 4, 3)
    faces = corners[:, [[1, 2, 3], [0, 2, 3], [0, 1, 3], [0, 1, 2]]]  # (k, 4 faces, 3, 3)
    distance = _triangle_distance(points[out][:, None, :], faces[:, :, 0], faces[:, :, 1],
                                  faces[:, :, 2])
    return float(distance.min(axis=1).max())


def _overlap_gradients(source, source_deformed, target, G):
    """(per-target-tet gradients, the target's rest vertices moved (#V, 3), how many target tets
    reach outside the source, how far outside they reach): the target's rest vertices follow the
    source's deformation through their embedding in the source's rest tets, and each target tet
    takes the gradient of that map over the whole tet. (Sampling G at target centroids instead
    lost 16 of 90 degrees of a bend on a differently tetrahedralized bar: a point sample misses
    how the source's strain varies across the target tet.) Where the extrapolated map flattens
    or inverts a tet, the source tet nearest its centroid gives G."""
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
    distance = _outside_distance(source, placed, target.vertices)
    return np.ascontiguousarray(H), moved, int(reaching_out.sum()), distance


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
    extrapolated, stats["outside_distance"] how far outside the farthest vertex is). anchors:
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
    unmatched, distance = 0, 0.0
    if correspondence == "compatible":
        if source.num_tets != target.num_tets or source.num_vertices != target.num_vertices \
                or not np.array_equal(np.sort(source.tets, axis=1), np.sort(target.tets, axis=1)):
            raise ValueError("compatible transfer needs the same tets in source and target "
                             f"({source.num_tets} and {target.num_tets} tets): make the target's "
                             "tets with compatible_state, or use correspondence='overlap'")
        moved = target.vertices + (np.asarray(source_deformed, dtype=np.float64) -
                                   source.vertices)
    elif correspondence == "overlap":
        G, moved, unmatched, distance = _overlap_gradients(source, source_deformed, target, G)
    else:
        raise ValueError(f"unknown correspondence {correspondence!r}: choose compatible or "
                         "overlap")
    if not (np.isfinite(max_step_degrees) and max_step_degrees > 0):
        raise ValueError(f"max_step_degrees must be > 0, got {max_step_degrees!r}")
    idx = np.zeros(0, dtype=np.int32) if anchors is None else \
        check.vertex_set(anchors, "anchors", target.num_vertices)
    r = native.transfer(target.native, np.ascontiguousarray(G), idx, moved,
                        check.metric(metric), float(max_step_degrees),
                        check.solver_options(options), cancel)
    if r["status"] == "invalid_input":
        raise ValueError(r["message"])
    quality = metrics(target, r["positions"], metric)
    stats = {key: r[key] for key in ("status", "message", "iterations", "seconds", "energy",
                                     "cg_iterations", "linear_solver")}
    stats.update({key: quality[key] for key in ("volume_ratio", "stretch", "min_det",
                                                "max_det", "inverted", "max_energy")})
    stats.update(unmatched=int(unmatched), outside_distance=distance, targets_reached=True,
                 handle_error=0.0)
    usable = r["status"] in check.USABLE
    positions = r["positions"] if usable else target.vertices
    return DeformResult(positions, positions, stats, quality["tet_energy"], r["energy_history"])


def rigid_fit(points, reference, weights=None):
    """The 4x4 rigid motion that best moves points (#P, 3) onto reference (#P, 3) in the least
    squares sense (Kabsch), point i weighted by weights[i] (#P values > 0; default all 1): how a
    part of a result was placed, apart from how it changed shape."""
    P = check.points(points, "points")
    Q = check.points(reference, "reference", len(P))
    w = np.ones(len(P)) if weights is None else np.asarray(weights, dtype=np.float64).ravel()
    if len(P) == 0:
        raise ValueError("rigid_fit needs at least one point")
    if w.shape != (len(P),) or not (np.isfinite(w).all() and (w > 0).all()):
        raise ValueError(f"weights must be {len(P)} finite values > 0")
    return native.rigid_fit(P, Q, w.tolist())
