# SPDX-License-Identifier: GPL-3.0-or-later
"""The bind stored with an object (helpers.store_bind), checked before use: loaded only when
it still fits the mesh, else the reason in words, cheaply for panel redraws."""
import numpy as np

from . import common, helpers
from .common import UserError


def load_current_bind(obj):
    """(TetMesh, Embedding or None, rest (#V, 3)) of the stored bind in object space; a
    UserError saying why when it cannot be used now (never deform with a stale bind)."""
    if not helpers.is_bound(obj):
        raise UserError(f"'{obj.name}' is not bound: press Bind first")
    _kind, tet_mesh, embedding, count = helpers.load_bind(obj)
    rest = helpers.vertex_positions(obj.data)
    if len(rest) != count:
        raise UserError(f"The bind is stale: '{obj.name}' had {count} vertices when it was bound "
                        f"and has {len(rest)} now. Press Bind again")
    common.check_finite(obj, rest, f"'{obj.name}'")
    bound = embedding.apply(tet_mesh.vertices) if embedding is not None else \
        tet_mesh.vertices[:count]
    moved = float(np.abs(bound - rest).max()) if count else 0.0
    if not moved <= 10 * common.TOLERANCE * max(common.diagonal(rest), 1e-12):
        raise UserError(f"The bind is stale: the vertices of '{obj.name}' were moved since it was "
                        "bound (edit shapes in a shape key instead). Press Bind again")
    return tet_mesh, embedding, rest


def bind_problem(obj):
    """Why the stored bind of obj cannot be used now (a sentence), or None when it can."""
    try:
        load_current_bind(obj)
    except UserError as error:
        return str(error)
    return None


# Panel redraws ask often: the full check runs once per distinct vertex state.
_problem_cache = {}


def bind_problem_cached(obj):
    """bind_problem(obj), recomputed only when the vertices changed since the last call; no
    check at all while they are exactly as they were at bind."""
    if not helpers.is_bound(obj):
        return bind_problem(obj)
    now = helpers.fingerprint(helpers.vertex_positions(obj.data))
    if now == helpers.bind_fingerprint(obj):
        return None
    state = (obj.name, now, helpers.bind_fingerprint(obj))
    if state not in _problem_cache:
        if len(_problem_cache) > 64:
            _problem_cache.clear()
        _problem_cache[state] = bind_problem(obj)
    return _problem_cache[state]
