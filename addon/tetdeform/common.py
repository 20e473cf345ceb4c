# SPDX-License-Identifier: GPL-3.0-or-later
"""The shared floor's ground: the user-facing error, the checked mesh object, the solve frame,
Object Mode around an edit, vertex-group reads and the operators' poll; every workflow
(Bind and Solve, Bake, Morph, Transfer, Learning, Live) stands on it and it on none."""
import contextlib
import json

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


def mesh_object(context, writes_object=True):
    """The active object, refused unless it is a mesh object of its own mesh (and
    library_problem finds nothing)."""
    return checked_mesh_object(context.active_object, writes_object)


def selected_meshes(context, applies=lambda obj: True):
    """The active object, then the other selected mesh objects that applies(obj) accepts: what
    an operator on every selected object runs on, in that order."""
    active = context.active_object
    return [active] + [obj for obj in context.selected_objects
                       if obj != active and helpers.is_mesh_object(obj) and applies(obj)]


def checked_mesh_object(obj, writes_object=True):
    """obj, refused unless it is a mesh object of its own mesh (and library_problem finds
    nothing)."""
    if not helpers.is_mesh_object(obj):
        raise UserError("Select a mesh object first")
    return single_user(obj, writes_object)


_MAKE_LOCAL = "Object > Relations > Make Local > Selected Objects and Data"


def library_problem(obj, writes_object=True):
    """Why what an operator writes to mesh object obj would be lost when the file is saved, or
    None: obj or its mesh linked from a library (Python may change them in memory, the file
    keeps the library's); with writes_object (an operator that writes the bind or settings on
    the object, not only shape keys into the mesh), a library override, which Blender saves
    without the add-on's properties."""
    if obj.library is not None:
        return (f"'{obj.name}' is linked from the library '{obj.library.filepath}': what "
                f"TetDeform writes to it would be lost when the file is saved. Make it local "
                f"first ({_MAKE_LOCAL}), or for Solve and Bake a library override with its own "
                "mesh (Object > Library Override > Make, then Object > Relations > Make Single "
                "User > Object & Data)")
    if obj.data.library is not None:
        owner = "library override" if obj.override_library is not None else "object"
        return (f"The mesh '{obj.data.name}' of the {owner} '{obj.name}' is linked from the "
                f"library '{obj.data.library.filepath}': the shape keys TetDeform writes into "
                "it would be lost when the file is saved. Give the object its own mesh first "
                f"(Object > Relations > Make Single User > Object & Data, or {_MAKE_LOCAL})")
    if writes_object and obj.override_library is not None:
        return (f"'{obj.name}' is a library override: Blender saves it without TetDeform's bind "
                f"and settings, so they would be lost. Make it local first ({_MAKE_LOCAL}); "
                "Solve and Bake work on an override with its own mesh")
    return None


def single_user(obj, writes_object=True):
    """obj, refused when it or its mesh is from a library (library_problem) or its mesh is
    shared with other objects."""
    problem = library_problem(obj, writes_object)
    if problem is not None:
        raise UserError(problem)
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


# Beside each vertex group or bone name setting `x` the settings hold `x_identity` (JSON, ""
# for none): what identifies the group or bone when that name is gone, so that a rename is
# followed, as Blender's own modifiers and constraints follow it (it renames their strings, not
# an add-on's). A declared property, not a custom one: Blender 5 keeps no custom properties on
# an add-on's property groups.
IDENTITY = "{}_identity"


def _identity(owner, attribute):
    stored = getattr(owner, IDENTITY.format(attribute))
    return json.loads(stored) if stored else None


def _remember(owner, attribute, identity):
    """Stores identity (a dict, or None to forget) for owner.<attribute>, when it changed (a
    write tags the object for an update)."""
    stored = json.dumps(identity) if identity is not None else ""
    if getattr(owner, IDENTITY.format(attribute)) != stored:
        setattr(owner, IDENTITY.format(attribute), stored)


def _group_identity(group, members):
    # The index stays through a rename; the members tell a group deleted (another one then
    # takes its index) from one renamed.
    return {"index": int(group.index), "members": helpers.fingerprint(members)}


def note_group(obj, owner, attribute):
    """Remembers what identifies the vertex group of obj that owner.<attribute> names (on a
    pick), or forgets it for a name that is no group."""
    group = obj.vertex_groups.get(getattr(owner, attribute))
    identity = None
    if group is not None:
        identity = _group_identity(group, helpers.vertex_group_members(obj, group.name))
    _remember(owner, attribute, identity)


def group_update(attribute):
    """The update of a vertex group name setting `attribute`: note_group on each pick."""
    return lambda owner, _context: note_group(owner.id_data, owner, attribute)


def follow_group(obj, owner, attribute):
    """The name of the vertex group owner.<attribute> names, following a rename: when no group
    has that name, the group with the remembered members (the one at the remembered index
    first, else the only one), whose name is then stored. None when there is no such group."""
    name = getattr(owner, attribute)
    if name in obj.vertex_groups:
        return name
    identity = _identity(owner, attribute)
    if identity is None:
        return None

    def same(group):
        members = helpers.vertex_group_members(obj, group.name)
        return helpers.fingerprint(members) == identity["members"]
    groups = list(obj.vertex_groups)
    index = identity["index"]
    if 0 <= index < len(groups) and same(groups[index]):  # the usual rename: one group read
        found = [groups[index]]
    else:
        found = [group for group in groups if same(group)]
    if len(found) != 1:
        return None
    setattr(owner, attribute, found[0].name)
    return found[0].name


def group_members(obj, owner, attribute, role):
    """(indices, weights) of the vertices in the vertex group owner.<attribute> names (following
    a rename), refused when missing or empty."""
    name = follow_group(obj, owner, attribute)
    if name is None:
        raise UserError(f"The {role} vertex group '{getattr(owner, attribute)}' does not exist "
                        f"on '{obj.name}'")
    members, weights = helpers.vertex_group_weights(obj, name)
    _remember(owner, attribute, _group_identity(obj.vertex_groups[name], members))
    if len(members) == 0:
        raise UserError(f"The {role} vertex group '{name}' is empty: assign vertices to it in "
                        "Edit Mode")
    return members, weights


def held_anchors(obj, name, members, weights):
    """The members of the anchor group `name` that are held (weight ANCHOR_WEIGHT or more),
    refused when it has members but none is held: the mesh would slide freely."""
    held = members[weights >= ANCHOR_WEIGHT]
    if len(held) == 0:
        raise UserError(f"No vertex of the anchor group '{name}' of '{obj.name}' has a weight of "
                        f"{ANCHOR_WEIGHT:g} or more (the highest is {weights.max():.3g}), and "
                        "only those are anchored: paint the anchored vertices at 1 (or above "
                        f"{ANCHOR_WEIGHT:g}) in Weight Paint or Edit Mode")
    return held


def _bone_identity(bone):
    # The rest matrix (armature space) stays through a rename, and is the bone's own unless
    # bones lie on each other (then a rename is not followed).
    return {"name": bone.name,
            "rest": [float(value) for row in bone.matrix_local for value in row]}


def _bone_matches(bone, identity):
    rest = np.array(identity["rest"], dtype=np.float64).reshape(4, 4)
    return np.allclose(np.array(bone.matrix_local), rest, rtol=0.0, atol=1e-6)


def _armature_bones(handle):
    control = handle.control
    if control is None or control.type != 'ARMATURE' or not handle.bone:
        return None
    return control.data.bones


def note_bone(handle):
    """Remembers what identifies the handle's bone (on a pick), forgetting it for a name that
    is no bone. True when the bone is the one remembered before under a name that is gone:
    the same bone renamed, whose handle keeps its rest pose."""
    bones = _armature_bones(handle)
    bone = bones.get(handle.bone) if bones is not None else None
    before = _identity(handle, "bone")
    renamed = (bone is not None and before is not None and before["name"] != bone.name
               and before["name"] not in bones and _bone_matches(bone, before))
    _remember(handle, "bone", None if bone is None else _bone_identity(bone))
    return renamed


def current_bone(handle):
    """The name the handle's bone has now in its armature: handle.bone, or when no bone has
    that name the one bone with the remembered rest matrix (renamed since); None when there is
    none (or no bone is named)."""
    bones = _armature_bones(handle)
    if bones is None:
        return None
    if handle.bone in bones:
        return handle.bone
    identity = _identity(handle, "bone")
    found = [] if identity is None else [b for b in bones if _bone_matches(b, identity)]
    return found[0].name if len(found) == 1 else None


def follow_bone(handle):
    """Follows a rename of the handle's bone: current_bone is stored as the handle's bone (its
    rest pose stays: note_bone)."""
    name = current_bone(handle)
    if name is not None and name != handle.bone:
        handle.bone = name


class MeshOperator:
    """The poll of the operators that work on the active mesh object: refused, greyed out with
    library_problem's message as the reason, for one whose changes would not be saved.
    writes_object: False for an operator that writes only shape keys (and modifiers) into the
    object's own mesh, which a library override with a local mesh keeps."""
    writes_object = True

    @classmethod
    def poll(cls, context):
        obj = context.active_object
        if not helpers.is_mesh_object(obj):
            return False
        problem = library_problem(obj, cls.writes_object)
        if problem is not None:
            cls.poll_message_set(problem)
            return False
        return True
