"""The deformation learning baseline: MeshIK (Sumner et al. 2005) on tets."""
import numpy as np

from . import validate as check
from .loader import native
from .morph import checked_states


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
    examples = checked_states(mesh, examples, "examples")
    fixed = check.vertex_set(fixed_vertices, "fixed_vertices", mesh.num_vertices)
    if len(fixed) == 0:
        raise ValueError("fixed_vertices must hold at least one vertex: without one the result "
                         "is free to translate")
    targets = check.points(fixed_positions, "fixed_positions", len(fixed))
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
        r = native.meshik(mesh.native, examples, fixed.tolist(), targets, bool(include_rest),
                          bool(linear), int(max_iterations), float(tolerance), list(w0))
    except ValueError as error:
        raise ValueError(f"meshik: {error}") from None
    r["weights"] = np.asarray(r["weights"], dtype=np.float64)
    r["energy_history"] = np.asarray(r["energy_history"], dtype=np.float64)
    return r
