"""The input checks every API function makes before the native call: arrays converted to the
dtypes and layouts the native side takes (int32 indices, C-contiguous float64 positions) and
ValueErrors naming the problem."""
import numpy as np

from .loader import native


METRICS = tuple(native.metric_names())  # "lsd", "imr", "arap", "stretch"
# Solver statuses whose positions are a usable deformation.
USABLE = ("converged", "iteration_limit", "time_limit")
_OPTION_NAMES = tuple(name for name in dir(native.SolverOptions()) if not name.startswith("_"))
# Options of the untangler (compatible_state, fit_cage) besides the solver's.
UNTANGLE_OPTIONS = ("max_outer", "max_inner")


def points(a, name, rows=None):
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


def integers(a, name):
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


def index_table(a, name, columns, count):
    """a as an int32 (m, columns) table of indices into `count` vertices."""
    t = integers(a, name)
    if t.ndim != 2 or t.shape[1] != columns:
        raise ValueError(f"{name} must have shape (m, {columns}), got {t.shape}")
    in_range(t, name, count)
    return t


def in_range(idx, name, count):
    if idx.size and (idx.min() < 0 or idx.max() >= count):
        bad = idx[(idx < 0) | (idx >= count)].ravel()[0]
        raise ValueError(f"{name} has index {int(bad)} outside 0..{count - 1}")


def vertex_set(a, name, count):
    """a as a 1-D int32 array of distinct indices into `count` points."""
    idx = integers(np.ravel(a) if np.ndim(a) == 0 else a, name)
    if idx.ndim != 1:
        raise ValueError(f"{name} must be a 1-D list of vertex indices, got shape {idx.shape}")
    in_range(idx, name, count)
    unique, counts = np.unique(idx, return_counts=True)
    if (counts > 1).any():
        raise ValueError(f"{name} lists vertex {int(unique[counts > 1][0])} more than once")
    return idx


def transform(a, name):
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


def metric(name):
    if name not in METRICS:
        raise ValueError(f"unknown metric {name!r}: choose one of {', '.join(METRICS)}")
    return name


def volume_stiffness(value, metric):
    """value as a float >= 0; a positive one only with a barrier metric."""
    try:
        kappa = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"volume_stiffness must be a number, got {value!r}") from None
    if not (np.isfinite(kappa) and kappa >= 0.0):
        raise ValueError(f"volume_stiffness must be a finite number >= 0, got {value!r}")
    if kappa > 0.0 and not native.has_barrier(metric):
        raise ValueError(f"volume_stiffness needs a barrier metric (lsd or imr), not {metric!r}")
    return kappa


def fraction(value, name):
    """value as a float in [0, 1]."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not 0.0 <= x <= 1.0:
        raise ValueError(f"{name} must be between 0 and 1, got {value!r}")
    return x


def tet_scale(U, mesh):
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


def surface(V, F):
    V = points(V, "V")
    return V, index_table(F, "F", 3, len(V))


def solver_options(options):
    solver = native.SolverOptions()
    for name, value in options.items():
        if name not in _OPTION_NAMES:
            raise ValueError(f"unknown solver option {name!r}; known: {', '.join(_OPTION_NAMES)}")
        try:
            setattr(solver, name, value)
        except TypeError:
            raise ValueError(f"solver option {name}={value!r} has the wrong type") from None
    if solver.max_iterations < 1 or not 0 < solver.flip_safety <= 1:
        raise ValueError("max_iterations must be >= 1 and 0 < flip_safety <= 1")
    return solver


def split_options(options, names):
    """(options named in names, the rest)."""
    own = {k: options.pop(k) for k in list(options) if k in names}
    return own, options


def untangle_options(own):
    """The untangler's caps (native UntangleOptions' defaults unless given): it stops on its own
    when every tet is positive or it stops improving; these only bound a run still improving."""
    values = {"max_outer": 10000, "max_inner": 1000}
    for name, value in own.items():
        if not isinstance(value, (int, np.integer)) or value < 1:
            raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
        values[name] = int(value)
    return values


def barrier_metric(name):
    """name, a metric with a barrier (infinite on inverted tets): lsd or imr."""
    metric(name)
    if name not in ("lsd", "imr"):
        raise ValueError(f"metric {name!r} has no barrier: a flip-free state needs lsd or imr")
    return name
