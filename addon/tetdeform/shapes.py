# SPDX-License-Identifier: GPL-3.0-or-later
"""Shapes given as surfaces (shape keys, objects of the same topology) made into tet states of a
bind: the compatible-target step the morph and the transfer share."""

import numpy as np

from . import api, common
from .common import UserError


def topology(mesh):
    """(vertex count, loop vertices, polygon loop starts) of a Blender mesh."""
    loops = np.empty(len(mesh.loops), dtype=np.int32)
    mesh.loops.foreach_get("vertex_index", loops)
    starts = np.empty(len(mesh.polygons), dtype=np.int32)
    mesh.polygons.foreach_get("loop_start", starts)
    return len(mesh.vertices), loops, starts


def check_same_topology(obj, other, role):
    """Refuses `other` unless it has the vertices and faces of obj (only moved vertices)."""
    count, loops, starts = topology(obj.data)
    other_count, other_loops, other_starts = topology(other.data)
    if (count != other_count or not np.array_equal(loops, other_loops)
            or not np.array_equal(starts, other_starts)):
        raise UserError(
            f"The topology of '{other.name}' differs from that of '{obj.name}' ({other_count} "
            f"against {count} vertices, {len(other_starts)} against {len(starts)} faces, or "
            f"faces through other vertices): {role}")


def tet_state(mesh, embedding, surface, label, metric="lsd"):
    """(tet positions, residual (#P, 3)) of the bind (mesh, embedding) taking the shape of
    surface (#P, 3, in the mesh's frame): a mesh bind's surface vertices moved there and its
    interior untangled (td.compatible_state; residual zero), or a cage fitted to the points
    (td.fit_cage; residual what the fit leaves)."""
    try:
        if embedding is None:
            return (api.compatible_state(mesh, surface, metric=metric).positions,
                    np.zeros_like(surface))
        fit = api.fit_cage(mesh, embedding, surface, metric=metric)
        return fit.positions, np.asarray(fit.residual)
    except ValueError as error:
        raise UserError(_refusal(label, error)) from None


def _refusal(label, error):
    """The user's sentence for a shape no flip-free tets fill: what was found, and what to do."""
    problem = getattr(error, "target_problem", "none")
    if problem == "inside out":
        return (f"{label[:1].upper() + label[1:]} is mirrored (inside out), so no flip-free tets "
                f"fill it: {error}. A negative scale applied to the shape, or a key made by "
                "mirroring it (a Mirror modifier's, say), does this: mirror it back (scale by -1 "
                "along the same axis), or make the mirrored pose with Shape Key Specials > "
                "Mirror Shape Key, which swaps the left and right vertices instead. Nothing was "
                "changed")
    if problem == "self-intersecting":
        return (f"No flip-free tets fill {label}: {error}. Move those faces apart in the shape "
                "(the vertex numbers are the mesh's). Nothing was changed")
    if len(getattr(error, "held_tets", ())):
        # Tets across a part too thin for TetGen's interior vertices (a flat hand), which no
        # Max Volume or Quality fills (issue 26: a plate 0.04 thick twisted 60 degrees kept 2
        # such tets from Quality 2 to 1.1 and Max Vol. 0 to 5e-5; a Voxel Cage morphs it), or a
        # bind made before Bind added interior vertices across thick parts.
        return (f"No flip-free tets fill {label}: {error}. Those tets have all four corners on "
                "the surface, across a part too thin for interior vertices (a flat hand, say): "
                "set Bind to Voxel Cage and press Bind (a lower Max Volume or Quality adds no "
                "vertex there). Press Bind again instead if the bind was made by a version "
                "before Bind added interior vertices. Nothing was changed")
    return f"No flip-free tets fill {label}: {error}. Nothing was changed"


def anchor_vertices(obj, embedding, owner, attribute):
    """Tet vertices held by the anchor group owner.<attribute> names: its vertices (mesh bind)
    or the cage vertices of the tets holding them (cage bind)."""
    members, weights = common.group_members(obj, owner, attribute, "anchor")
    members = common.held_anchors(obj, getattr(owner, attribute), members, weights)
    if embedding is None:
        return members
    vertices, bary = embedding.points(members)
    return np.unique(vertices[bary > 0]).astype(np.int32)
