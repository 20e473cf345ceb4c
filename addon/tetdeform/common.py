# SPDX-License-Identifier: GPL-3.0-or-later
"""The shared floor's ground: the user-facing error, the checked mesh object, the solve frame,
Object Mode around an edit, vertex-group reads and the operators' poll; every workflow
(Bind and Solve, Bake, Morph, Transfer, Learning, Live) stands on it and it on none."""
import contextlib

import bpy
import numpy as np

from . import helpers


# Events a running solve lets through, so that the view can still be navigated.
NAVIGATION = {'MIDDLEMOUSE', 'WHEELUPMOUSE', 'WHEELDOWNMOUSE', 'TRACKPADPAN', 'TRACKPADZOOM',
              'MOUSEMOVE', 'INBETWEEN_MOUSEMOVE'}
# Relative to the bounding-box diagonal: moves below this are no move, rest edits above it stale.
TOLERANCE = 1e-6
# Anchor vertices are those with at least this weight in the anchor group.
ANCHOR_WEIGHT = 0.5


class UserError(Exception):
    """A problem the user can fix; operators report its message as it is. object_name: the
    object it is about, for an operator working on several."""

    def __init__(self, message, object_name=None):
        super().__init__(message)
        self.object_name = object_name


def diagonal(points):
    """The length of the bounding-box diagonal of points (#P, 3); 0 for none."""
    return float(np.linalg.norm(points.max(axis=0) - points.min(axis=0))) if len(points) else 0.0


@contextlib.contextmanager
def object_mode(context):
    """Runs the body in Object Mode and goes back to the mode the user was in, even on errors:
    Edit-mode changes (e.g. to a shape key) live in the edit mesh until Object Mode loads them,
    and shape keys written in Object Mode reach the edit mesh when it is entered again."""
    obj = context.active_object
    mode = obj.mode if obj is not None else 'OBJECT'
    if mode != 'OBJECT':
        bpy.ops.object.mode_set(mode='OBJECT')
    try:
        yield
    finally:
        if mode != 'OBJECT' and context.active_object == obj and obj.mode != mode:
            bpy.ops.object.mode_set(mode=mode)


def mesh_object(context):
    """The active object, refused unless it is a mesh object of its own mesh."""
    return checked_mesh_object(context.active_object)


def selected_meshes(context, applies=lambda obj: True):
    """The active object, then the other selected mesh objects that applies(obj) accepts: what
    an operator on every selected object runs on, in that order."""
    active = context.active_object
    return [active] + [obj for obj in context.selected_objects
                       if obj != active and helpers.is_mesh_object(obj) and applies(obj)]


def checked_mesh_object(obj):
    """obj, refused unless it is a mesh object of its own mesh."""
    if not helpers.is_mesh_object(obj):
        raise UserError("Select a mesh object first")
    return single_user(obj)


def single_user(obj):
    """obj, refused when its mesh is shared with other objects."""
    if obj.data.users > 1:
        # Linked duplicates (Alt+D) share the mesh and so its shape keys: a result written for
        # one would move the others too.
        raise UserError(f"The mesh '{obj.data.name}' of '{obj.name}' is shared by "
                        f"{obj.data.users} objects (a linked duplicate): a result would move "
                        "them all. Make it single user first (Object > Relations > Make Single "
                        "User > Object & Data)")
    return obj


def check_finite(obj, points, what):
    """Refuses points (#P, 3) of obj with a coordinate that is not a number, naming the vertex."""
    bad = helpers.first_non_finite(points)
    if bad is not None:
        raise UserError(f"Vertex {bad} of {what} has a coordinate that is not a number "
                        f"({tuple(points[bad].tolist())}): fix or delete it in Edit Mode first")


def solve_frame(obj):
    """obj's helpers.SolveFrame, its refusal (e.g. a zero scale) as a UserError."""
    try:
        return helpers.SolveFrame(obj)
    except ValueError as error:
        message = str(error)
        raise UserError(message[:1].upper() + message[1:]) from None


def group_members(obj, name, role):
    """(indices, weights) of the vertices in the group, refused when missing or empty."""
    if name not in obj.vertex_groups:
        raise UserError(f"The {role} vertex group '{name}' does not exist on '{obj.name}'")
    members, weights = helpers.vertex_group_weights(obj, name)
    if len(members) == 0:
        raise UserError(f"The {role} vertex group '{name}' is empty: assign vertices to it in "
                        "Edit Mode")
    return members, weights


class MeshOperator:
    """The poll of the operators that work on the active mesh object."""
    @classmethod
    def poll(cls, context):
        return helpers.is_mesh_object(context.active_object)
