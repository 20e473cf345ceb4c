"""Issue 27's scenes and figures of surface smoothness, shared by its tests and bench.

The figures judge the surface an animator sees: on every interior edge of a dense surface away
from the anchors and the handle, the change (rest -> deformed, degrees) of the dihedral angle. A
smooth deformation of a smooth surface changes it smoothly; a kink along a cage tet's face
shows as a spike on the edges that cross it.
"""
import numpy as np


def arm(around=64, rings=161, radius=0.25, length=4.0):
    """The closed cylinder "arm" along z, centred at the origin: (V (#V, 3), F (#F, 3)), caps
    triangulated about a centre vertex each (the last two vertices)."""
    phi = 2 * np.pi * np.arange(around) / around
    z = np.linspace(-length / 2, length / 2, rings)
    V = np.column_stack([np.tile(radius * np.cos(phi), rings), np.tile(radius * np.sin(phi), rings),
                         np.repeat(z, around)])
    V = np.vstack([V, [[0, 0, -length / 2], [0, 0, length / 2]]])
    i = np.arange(around)
    j = (i + 1) % around
    quads = [np.column_stack([r * around + i, r * around + j, (r + 1) * around + j,
                              (r + 1) * around + i]) for r in range(rings - 1)]
    q = np.vstack(quads)
    F = np.vstack([q[:, [0, 1, 2]], q[:, [0, 2, 3]]])
    bottom, top = len(V) - 2, len(V) - 1
    cap0 = np.column_stack([np.full(around, bottom), j, i])
    cap1 = np.column_stack([np.full(around, top), (rings - 1) * around + i,
                            (rings - 1) * around + j])
    return V, np.vstack([F, cap0, cap1]).astype(np.int32)


def arm_constraints(V, length=4.0, fraction=0.3):
    """(anchors, handle) of the arm: the lower and upper `fraction` of its length."""
    z = V[:, 2]
    cut = length / 2 - fraction * length
    return np.flatnonzero(z < -cut + 1e-9).astype(np.int32), \
        np.flatnonzero(z > cut - 1e-9).astype(np.int32)


def arm_bend(bend=90.0, twist=90.0):
    """The handle's 4x4 transform: twisted `twist` degrees about the arm's axis, then bent
    `bend` degrees about the y axis through the arm's middle (the origin)."""
    def rotation(axis, degrees):
        a = np.radians(degrees)
        c, s = np.cos(a), np.sin(a)
        M = np.eye(4)
        k = [(1, 2), (2, 0), (0, 1)][axis]
        M[k[0], k[0]] = M[k[1], k[1]] = c
        M[k[0], k[1]], M[k[1], k[0]] = -s, s
        return M
    return rotation(1, bend) @ rotation(2, twist)


def enclosed_volume(V, F):
    """Volume a closed, outward-oriented surface V (#V, 3), F (#F, 3) encloses."""
    V = np.asarray(V)
    return float(np.einsum("ij,ij->i", V[F[:, 0]], np.cross(V[F[:, 1]], V[F[:, 2]])).sum() / 6)


def interior_edges(F):
    """(edges (#E, 2), opposite (#E, 2), faces (#E, 2)) of the edges with exactly two faces:
    the edge's vertices, the two faces' third vertices, and the faces."""
    F = np.asarray(F)
    half = np.vstack([F[:, [0, 1, 2]], F[:, [1, 2, 0]], F[:, [2, 0, 1]]])
    face = np.tile(np.arange(len(F)), 3)
    key = np.sort(half[:, :2], axis=1)
    order = np.lexsort((key[:, 1], key[:, 0]))
    key, half, face = key[order], half[order], face[order]
    same = (key[1:] == key[:-1]).all(axis=1)
    first = np.flatnonzero(same)
    single = np.ones(len(key), bool)  # edges seen three times or more are left out
    single[1:-1] = ~(same[1:] & same[:-1])
    first = first[single[first] & single[first + 1]]
    return key[first], np.column_stack([half[first, 2], half[first + 1, 2]]), \
        np.column_stack([face[first], face[first + 1]])


def dihedral_change(V0, V1, F, edges, faces):
    """Degrees by which each interior edge's dihedral angle (between its faces' normals)
    changes from V0 to V1 (#V, 3 each)."""
    def angles(V):
        n = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
        n /= np.linalg.norm(n, axis=1, keepdims=True)
        a, b = n[faces[:, 0]], n[faces[:, 1]]
        e = V[edges[:, 1]] - V[edges[:, 0]]
        e /= np.linalg.norm(e, axis=1, keepdims=True)
        # Signed, so a crease that flips from convex to concave counts in full.
        return np.degrees(np.arctan2(np.einsum("ij,ij->i", np.cross(a, b), e),
                                     np.einsum("ij,ij->i", a, b)))
    d = angles(V1) - angles(V0)
    return np.abs((d + 180.0) % 360.0 - 180.0)


def judged_edges(V, F, constrained, clearance=0.1):
    """(edges, opposite, faces, mask) where mask keeps the interior edges whose four vertices
    (the edge's and the two opposite) are free and at least `clearance` from every constrained
    vertex (rest positions V)."""
    edges, opposite, faces = interior_edges(F)
    quad = np.column_stack([edges, opposite])
    free = np.ones(len(V), bool)
    free[constrained] = False
    far = _distance_to(V, V[constrained]) >= clearance
    return edges, opposite, faces, (free & far)[quad].all(axis=1)


def _distance_to(P, Q, chunk=4096):
    """Each point of P's distance to the nearest point of Q (brute force in chunks; inf for
    no Q)."""
    out = np.full(len(P), np.inf)
    if len(Q) == 0:
        return out
    for s in range(0, len(P), chunk):
        d = ((P[s:s + chunk, None, :] - Q[None, ::max(1, len(Q) // 4000), :]) ** 2).sum(axis=2)
        out[s:s + chunk] = np.sqrt(d.min(axis=1))
    return out


def dent_figure(V0, V1, F, constrained, clearance=0.1):
    """p99 of the dihedral change over the judged edges (degrees)."""
    edges, _opposite, faces, mask = judged_edges(V0, F, constrained, clearance)
    return float(np.percentile(dihedral_change(V0, V1, F, edges[mask], faces[mask]), 99))


def crease_figure(V0, V1, F, constrained, point_tet, constrained_tets, clearance=0.1):
    """(ratio, p99 crossing, p99 inside): over the judged edges whose four vertices lie in cage
    tets holding no constrained point, the p99 dihedral change of the edges whose four vertices
    are not all in one cage tet divided by that of the edges inside one. point_tet (#V,): each
    surface vertex's cage tet; constrained_tets: the tets holding a constrained point."""
    edges, opposite, faces, mask = judged_edges(V0, F, constrained, clearance)
    quad = np.column_stack([edges, opposite])
    tets = np.asarray(point_tet)[quad]
    mask &= ~np.isin(tets, constrained_tets).any(axis=1)
    inside = (tets == tets[:, :1]).all(axis=1)
    change = dihedral_change(V0, V1, F, edges, faces)
    across = float(np.percentile(change[mask & ~inside], 99))
    within = float(np.percentile(change[mask & inside], 99))
    return across / within, across, within
