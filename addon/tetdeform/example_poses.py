# SPDX-License-Identifier: GPL-3.0-or-later
"""Deformation learning's input (the paper's Sec. 5.4, Eq. 9): the ticked shape keys of the
object, or of its Source, as tet states of its bind, and the weights a solve found."""
import numpy as np

from . import helpers, shapes
from .common import UserError


def example_object(obj):
    """The object whose shape keys are the examples: the Source, or obj itself."""
    return obj.tetdeform_learning.source or obj


def candidate_keys(obj):
    """Shape keys that may be examples: all of the example object's but its reference key and
    obj's result key."""
    keys = example_object(obj).data.shape_keys
    if keys is None:
        return []
    skip = {keys.reference_key.name}
    if example_object(obj) == obj:
        skip.add(obj.tetdeform.result_shape_key)
    return [k for k in keys.key_blocks if k.name not in skip]


# Tet states of example keys, by (object, key, digests of the key's positions and the bind):
# untangling a mesh bind's interior (or fitting a cage) per key is the slow part, and a bake or
# a sequence of solves asks for the same keys again.
_STATES = {}


def _tet_state(mesh, embedding, frame, positions, label, metric):
    signature = (hash(positions.tobytes()), hash(mesh.vertices.tobytes()),
                 None if embedding is None else hash(embedding.tet.tobytes()))
    if signature not in _STATES:
        if len(_STATES) > 64:
            _STATES.clear()
        _STATES[signature] = shapes.tet_state(mesh, embedding, frame.points(positions), label,
                                              metric)[0]
    return _STATES[signature]


def example_states(obj, mesh, embedding, frame, metric):
    """(tet states, the source's rest state or None, weight labels) of the ticked example keys
    for gather, or (None, None, None) when learning is off; refuses missing keys, none ticked,
    keys that are the rest pose and a source of another topology. A Source's keys and Basis
    become tet states of obj's bind (the same tets: the paper's X != Y case)."""
    settings = obj.tetdeform_learning
    if not settings.use:
        return None, None, None
    source = example_object(obj)
    if source != obj:
        shapes.check_same_topology(obj, source, "a learning Source must have the vertices and "
                                                "faces of the object")
    names = [e.name for e in settings.examples]
    if not names:
        raise UserError("Learn from Examples is on but no example key is ticked: tick "
                        "the shape keys to learn from, or turn learning off")
    blocks = source.data.shape_keys.key_blocks if source.data.shape_keys else {}
    states = []
    for name in names:
        if name not in blocks:
            raise UserError(f"The example key '{name}' no longer exists in "
                            f"'{source.name}': untick it in Learn from Examples")
        key = blocks[name]
        moved = helpers.shape_key_positions(key) - helpers.shape_key_positions(key.relative_key)
        size = float(np.ptp(helpers.shape_key_positions(key.relative_key), axis=0).max()) or 1.0
        if key == key.relative_key or np.abs(moved).max() <= 1e-9 * size:
            raise UserError(f"The example key '{name}' is the same as Basis: it "
                            "teaches nothing. Shape it into an example pose, or "
                            "untick it")
        states.append(_tet_state(mesh, embedding, frame, helpers.shape_key_positions(key),
                                 f"the example key '{name}'", metric))
    rest = None
    if source != obj:
        basis = helpers.shape_key_positions(source.data.shape_keys.reference_key)
        rest = _tet_state(mesh, embedding, frame, basis, f"the Basis of '{source.name}'", metric)
    labels = (["Rest"] if settings.include_rest else []) + names
    return states, rest, labels


def store_weights(obj, result):
    """Keeps the solved weights of a learning solve for Last Solve ('' otherwise)."""
    labels = getattr(result.problem, "example_labels", None)
    obj.tetdeform_learning.stat_weights = "" if result.weights is None else ", ".join(
        f"{label} {w:.3f}" for label, w in zip(labels, result.weights))
