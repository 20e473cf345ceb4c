"""Morphing (the paper's Sec. 5.2): compatible tet states of a shape, K-way blends (Eq. 6) and
morph sequences."""
import dataclasses

import numpy as np

from . import validate as check
from .deform import DeformResult, metrics
from .embedding import Embedding
from .loader import native
from .mesh import TetMesh


@dataclasses.dataclass(eq=False)  # results hold arrays: compared by identity, as before
class CompatibleState:
    """A tet state compatible with a mesh or cage: positions (#V, 3) flip-free; stats: status,
    iterations, seconds, inverted, min_det, message (and residual for a cage fit); residual:
    (#P, 3) targets minus the fitted embedded points (cage fit), else None."""

    positions: np.ndarray
    stats: dict
    residual: np.ndarray = None

    def __repr__(self):
        return f"CompatibleState({self.stats['status']}, {self.stats['inverted']} inverted)"


@dataclasses.dataclass(eq=False)  # results hold arrays: compared by identity, as before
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

    samples: np.ndarray
    positions: list
    stats: list
    crossfade: dict
    status: str
    message: str
    total_seconds: float

    @property
    def ok(self):
        return self.status == "converged"

    def __repr__(self):
        return (f"MorphResult({self.status}, {len(self.positions)} samples, "
                f"{self.total_seconds:.3f} s)")


def checked_states(mesh, states, name="states"):
    """The states as checked (#V, 3) arrays, each flip-free on the tets of mesh."""
    if not isinstance(mesh, TetMesh):
        raise ValueError(f"mesh must be a TetMesh, got {type(mesh).__name__}")
    if not isinstance(states, (list, tuple)) or len(states) < 1:
        raise ValueError(f"{name} must be a list of (#V, 3) arrays")
    checked = []
    for k, state in enumerate(states):
        X = check.points(state, f"state {k}", mesh.num_vertices)
        q = native.compute_metrics(mesh.native, X, "stretch")
        if q["inverted"]:
            bad = int(np.argmax(np.isinf(native.compute_metrics(mesh.native, X, "lsd")
                                         ["tet_energy"])))
            raise ValueError(f"state {k} is not flip-free on the mesh's tets: {q['inverted']} "
                             f"inverted or flat tets (first: tet {bad})")
        checked.append(X)
    return checked


def _anchors(mesh, anchors, states):
    if anchors is None:
        return np.zeros(0, dtype=np.int32)
    idx = check.vertex_set(anchors, "anchors", mesh.num_vertices)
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
    targets = check.points(surface_targets, "surface_targets", n)
    own, rest = check.split_options(dict(options), check.UNTANGLE_OPTIONS)
    untangle = check.untangle_options(own)
    solver = check.solver_options(rest)
    r = native.compatible_state(mesh.native, list(range(n)), targets,
                                check.barrier_metric(metric), solver, untangle["max_outer"],
                                untangle["max_inner"])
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
    Y = check.points(targets, "targets", embedding.num_points)
    if not (np.isfinite(data_weight) and data_weight > 0):
        raise ValueError(f"data_weight must be > 0, got {data_weight!r}")
    own, rest = check.split_options(dict(options), check.UNTANGLE_OPTIONS)
    if rest:
        raise ValueError(f"unknown fit_cage options: {', '.join(rest)}")
    untangle = check.untangle_options(own)
    r = native.fit_cage(cage.native, embedding.vertices, embedding.bary, Y,
                        check.barrier_metric(metric), float(data_weight), untangle["max_outer"],
                        untangle["max_inner"])
    if not r["ok"]:
        raise ValueError(f"fit_cage: {r['message']}")
    q = metrics(cage, r["positions"], metric)
    # The fit's data term is on the linear rows; a smoothed embedding shows the points
    # elsewhere, and the residual is what is left against what shows.
    residual = r["residual"] if embedding.shown is None else Y - embedding.apply(r["positions"])
    stats = {"status": r["status"], "iterations": r["iterations"], "seconds": r["seconds"],
             "inverted": q["inverted"], "min_det": q["min_det"], "message": r["message"],
             "residual": float(np.linalg.norm(residual, axis=1).max(initial=0.0))}
    return CompatibleState(r["positions"], stats, residual)


def interpolate(mesh, states, weights, start=None, anchors=None, metric="lsd", cancel=None,
                volume_stiffness=0.0, **options):
    """One K-way blend of flip-free states (a list of K (#V, 3) arrays over mesh's tets) with
    weights (K,) >= 0: minimises sum_k w_k E_k (Eq. 6 for K = 2) from start (default: the state
    of largest weight). Anchors go to the blend of their positions in the states; without
    anchors the result is aligned rigidly to the blend sum_k w_k M_k. volume_stiffness adds
    kappa (log det J)^2 to every term (lsd and imr only). Returns a DeformResult."""
    states = checked_states(mesh, states)
    w = np.asarray(weights, dtype=np.float64).ravel()
    if w.shape != (len(states),) or not np.isfinite(w).all() or (w < 0).any() or w.sum() <= 0:
        raise ValueError(f"weights must be {len(states)} finite values >= 0, not all zero")
    X0 = (states[int(np.argmax(w))] if start is None
          else check.points(start, "start", mesh.num_vertices))
    idx = _anchors(mesh, anchors, states)
    kappa = check.volume_stiffness(volume_stiffness, check.metric(metric))
    r = native.interpolate(mesh.native, states, w.tolist(), X0, idx.tolist(), metric, kappa,
                           check.solver_options(options), cancel)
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
    states = checked_states(mesh, states)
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
    kappa = check.volume_stiffness(volume_stiffness, check.metric(metric))
    tolerance = float(crossfade_tolerance)
    if not (np.isfinite(tolerance) and tolerance >= 0):
        raise ValueError(f"crossfade_tolerance must be a finite number >= 0, got "
                         f"{crossfade_tolerance!r}")
    if not isinstance(max_samples, (int, np.integer)) or max_samples < 2:
        raise ValueError(f"max_samples must be an integer >= 2, got {max_samples!r}")
    r = native.morph_sequence(mesh.native, states, s.tolist(), idx.tolist(), metric, kappa,
                              check.solver_options(options), bool(predictor), tolerance,
                              int(max_samples), progress, cancel)
    positions = [sample["positions"] for sample in r["samples"]]
    stats = [_sample_stats(mesh, X, sample, metric) for X, sample in zip(positions, r["samples"])]
    crossfade = r["crossfade"] if tolerance > 0 else None
    return MorphResult(np.asarray(r["values"]), positions, stats, crossfade, r["status"],
                       r["message"], r["total_seconds"])
