# SPDX-License-Identifier: GPL-3.0-or-later
"""Gathering a Deformation from an object: its checked bind, anchors, handles (controls and
their motion relative to the object, weights, a shape key), a scale region and the learning
examples, in the solve frame; every problem as a UserError."""
import numpy as np

from . import api, common, example_poses, helpers, regions, results, skinning, stored_bind
from .common import UserError


# Handle vertices are grouped by weight to this precision (each level is one constraint group).
_WEIGHT_LEVELS = 1000


class Reads:
    """What gather() reads from an object: its checked bind, the bind's tet mesh in the solve
    frame and its vertex groups."""

    def bind(self, obj):
        return stored_bind.load_current_bind(obj)

    def solve_mesh(self, _obj, frame, object_mesh):
        return frame.tet_mesh(object_mesh)

    def group(self, obj, owner, attribute, role):
        """common.group_members of the vertex group owner.<attribute> names."""
        return common.group_members(obj, owner, attribute, role)

    def weights(self, obj):
        return skinning.Weights(obj)

    def skin(self, obj):
        """obj's skinning.Skin at the current pose, or None without Armature modifiers."""
        try:
            return skinning.skin(obj, lambda: self.weights(obj))
        except ValueError as error:
            message = str(error)
            raise UserError(message[:1].upper() + message[1:]) from None


class CachedReads(Reads):
    """Reads made once and reused by every gather() given it: for a bake, whose frames change
    neither the mesh nor its groups, while reading them costs more than a frame's solve on a
    dense mesh (the group weights are a Python loop over the vertices)."""

    def __init__(self):
        self._values = {}

    def _once(self, key, read):
        if key not in self._values:
            self._values[key] = read()
        return self._values[key]

    def bind(self, obj):
        return self._once(("bind", obj.as_pointer()), lambda: super(CachedReads, self).bind(obj))

    def solve_mesh(self, obj, frame, object_mesh):
        """One tet mesh for all the frames whose solve frame is the same (an object that does
        not turn or scale): building it is a pass over the tets, and a bake keeps it per frame."""
        return self._once(("mesh", obj.as_pointer(), frame.linear.tobytes()),
                          lambda: super(CachedReads, self).solve_mesh(obj, frame, object_mesh))

    def group(self, obj, owner, attribute, role):
        return self._once(("group", owner.as_pointer(), attribute),
                          lambda: super(CachedReads, self).group(obj, owner, attribute, role))

    def weights(self, obj):
        """The vertex weights, read once: the pose changes from frame to frame, they do not."""
        return self._once(("weights", obj.as_pointer()),
                          lambda: super(CachedReads, self).weights(obj))


def control_motion(obj, handle):
    """helpers.handle_transform of the handle, refused when its control is missing, deleted,
    names a missing bone (a renamed one is followed), or mirrors or flattens the handle."""
    name = handle.vertex_group
    control = handle.control
    if control is None:
        raise UserError(f"Handle '{name}' has no control object: pick an Empty, or an armature "
                        "and one of its bones")
    if not control.users_scene:  # deleted (X) but kept alive by the handle's pointer
        raise UserError(f"The control '{control.name}' of handle '{name}' is in no scene (was it "
                        "deleted?): pick another control")
    common.follow_bone(handle)
    try:
        motion = helpers.handle_transform(obj, handle)
    except KeyError:
        raise UserError(f"The armature '{control.name}' of handle '{name}' has no bone "
                        f"'{handle.bone}': pick one of its bones") from None
    if handle.bone and control.type == 'ARMATURE':
        control_name = f"bone '{handle.bone}' of '{control.name}'"
    else:
        control_name = f"control '{control.name}'"
    if not np.isfinite(motion).all():
        raise UserError(f"The transform of the {control_name} is not finite")
    det = np.linalg.det(motion[:3, :3])
    if det < 0:
        raise UserError(f"The {control_name} of handle '{name}' is mirrored since bind "
                        "(a negative scale): the handle would be turned inside out, which no "
                        "mesh can follow without inverting. Give it positive scales")
    if not abs(det) > 1e-12:
        raise UserError(f"The {control_name} of handle '{name}' is scaled to zero: "
                        "it would flatten the handle")
    return motion


def object_handles(obj, frame, rest, reads):
    """(names, vertex arrays, 4x4 transforms in the solve frame) of the handles driven by
    control objects. A vertex of weight w follows the fraction w of its control's motion
    (helpers.partial_transform); each weight level is one constraint group."""
    names, groups, transforms = [], [], []
    for number, handle in enumerate(obj.tetdeform.handles, start=1):
        if not handle.vertex_group:
            raise UserError(f"Handle {number} has no vertex group")
        motion = control_motion(obj, handle)
        members, weights = reads.group(obj, handle, "vertex_group", "handle")
        transform = frame.transform(motion)
        pivot = frame.points(rest[members]).mean(axis=0)
        levels = np.round(weights * _WEIGHT_LEVELS).astype(int)
        for level in np.unique(levels)[::-1]:
            label = f"the handle '{handle.vertex_group}'"
            if level < _WEIGHT_LEVELS:
                label += f" (weight {level / _WEIGHT_LEVELS:g})"
            names.append(label)
            groups.append(members[levels == level])
            transforms.append(transform if level == _WEIGHT_LEVELS else
                              helpers.partial_transform(transform, level / _WEIGHT_LEVELS, pivot))
    return names, groups, transforms


def _shape_key_handles(obj, rest):
    """(vertices, targets in object space) of the vertices moved in the handle shape key."""
    settings = obj.tetdeform
    name = settings.handle_shape_key
    keys = obj.data.shape_keys
    key = keys.key_blocks.get(name) if keys is not None else None
    if key is None:
        raise UserError(f"The handle shape key '{name}' does not exist on '{obj.name}'")
    if name == settings.result_shape_key or key == keys.reference_key:
        raise UserError(f"The handle shape key '{name}' must be another key than Basis and the "
                        "result key")
    positions = helpers.shape_key_positions(key)
    common.check_finite(obj, positions, f"the shape key '{name}'")
    moved = np.flatnonzero(np.linalg.norm(positions - rest, axis=1)
                           > common.TOLERANCE * common.diagonal(rest))
    if len(moved) == 0:
        raise UserError(f"No vertex is moved in the shape key '{name}': move the handle vertices "
                        "in that key in Edit Mode")
    return moved.astype(np.int32), positions[moved]


def _scale_axes(obj, frame):
    """The rotation (3x3) whose columns are the Scale axes in the solve frame."""
    settings = obj.tetdeform
    if settings.scale_axes == 'OBJECT':
        linear = frame.linear
    else:
        axes = settings.scale_axes_object
        if axes is None or not axes.users_scene:
            raise UserError("Pick the Empty whose axes Scale follows, or set Axes to Object")
        linear = np.array(axes.matrix_world)[:3, :3]
    u, _s, vt = np.linalg.svd(linear)
    rotation = u @ vt
    return rotation if np.linalg.det(rotation) > 0 else -rotation  # a mirror: the same axes


def _scale_region(obj, frame, mesh, embedding, reads):
    """Per-tet scale targets (#T, 3, 3) of the Scale Region group (Fig. 5)."""
    settings = obj.tetdeform
    members, weights = reads.group(obj, settings, "scale_group", "scale region")
    painted = np.zeros(len(obj.data.vertices))
    painted[members] = weights
    on_tets = regions.tet_vertex_weights(mesh, painted, embedding)
    return api.region_scale(mesh, on_tets, tuple(settings.scale_factors),
                            frame=_scale_axes(obj, frame))


def constraint_groups(obj, frame, rest, reads, skin):
    """(anchors or None, handle names, groups, targets in the solve frame) of obj's settings at
    the current frame. Under Armature modifiers (skin, a skinning.Skin) the solve is of what
    shows: the anchors are held where the armature shows them (a group of position targets,
    after the shape-key handle) and the shape-key handle's targets are shown through it."""
    settings = obj.tetdeform
    anchors = None
    if settings.anchor_group:
        members, weights = reads.group(obj, settings, "anchor_group", "anchor")
        anchors = common.held_anchors(obj, settings.anchor_group, members, weights)
    names, groups, targets = object_handles(obj, frame, rest, reads)
    if settings.handle_shape_key:
        vertices, positions = _shape_key_handles(obj, rest)
        names.append(f"the shape key '{settings.handle_shape_key}'")
        groups.append(vertices)
        shown = positions if skin is None else skin.apply(positions, vertices)
        targets.append(frame.points(shown))
    if skin is not None and anchors is not None and len(anchors):
        names.append(f"the anchors '{settings.anchor_group}'")
        groups.append(anchors)
        targets.append(frame.points(skin.apply(rest[anchors], anchors)))
        anchors = None
    return anchors, names, groups, targets


def _check_result_key(obj):
    """Refuses a Result Key name the result must not be written to: Basis's, or a key the
    add-on did not write (it would be overwritten)."""
    name = obj.tetdeform.result_shape_key
    keys = obj.data.shape_keys
    if not name or (keys is not None and keys.reference_key.name == name):
        raise UserError("Choose a result shape key name other than the Basis key's")
    key = keys.key_blocks.get(name) if keys is not None else None
    if key is not None and not results.is_written(obj, key):
        raise UserError(f"The shape key '{name}' of '{obj.name}' was not written by TetDeform "
                        "(made or edited by hand): the result would overwrite it. Rename that "
                        "key, or choose another Result Key name in the Solve panel")


def _warm_start(problem_mesh, frame, names, start):
    """(start positions, from_transforms) in the solve frame `frame`, continuing from an earlier
    result of the same bind: solved in the object's solve frame then, which differs when the
    object turned or scaled since (a rig's root carrying it)."""
    if not isinstance(start, api.DeformResult):
        raise TypeError("start must be the DeformResult of an earlier solve of this object")
    if start.positions.shape != problem_mesh.vertices.shape:
        raise UserError("The earlier result belongs to another bind: solve from rest")
    reached = dict(zip(start.problem.handle_names, start.problem.transforms))
    return frame.from_frame(start.problem.solve_frame, start.positions,
                            [reached.get(name) for name in names])


class SolveInputs:
    """What gather() read from Blender for one solve of an object: the tet mesh in the solve
    frame, the handle names and the api.Deformation's other arguments. problem() builds the
    Deformation from any start, and touches no bpy data: a bake reads every frame's inputs
    first and builds and solves the frames on a worker thread."""

    def __init__(self, mesh, frame, names, arguments, example_labels, skin):
        self.mesh, self.frame, self.names = mesh, frame, names
        self.arguments, self.example_labels = arguments, example_labels
        self.skin = skin

    def problem(self, start=None):
        """The api.Deformation, warm-started from start (the DeformResult of an earlier solve
        of the same bind: its handles go on from where they were), or from rest."""
        positions, from_transforms = (None, None) if start is None else \
            _warm_start(self.mesh, self.frame, self.names, start)
        try:
            problem = api.Deformation(self.mesh, start=positions, handle_names=self.names,
                                      from_transforms=from_transforms, **self.arguments)
        except ValueError as error:
            message = str(error)
            raise UserError(message[:1].upper() + message[1:]) from None
        problem.solve_frame = self.frame
        problem.example_labels = self.example_labels
        problem.skin = self.skin  # what results.key_points inverts
        return problem


def gather_inputs(obj, reads=None):
    """The SolveInputs of obj's current settings at the current frame, with every problem as a
    UserError. reads: a CachedReads shared by a sequence of calls (default: read everything
    now)."""
    settings = obj.tetdeform
    reads = reads or Reads()
    _check_result_key(obj)
    object_mesh, embedding, rest = reads.bind(obj)
    frame = common.solve_frame(obj)
    mesh = reads.solve_mesh(obj, frame, object_mesh)
    skin = reads.skin(obj)
    anchors, names, groups, targets = constraint_groups(obj, frame, rest, reads, skin)
    tet_scale = (_scale_region(obj, frame, mesh, embedding, reads) if settings.scale_group
                 else None)
    if not groups and tet_scale is None:
        raise UserError("No handles: add a handle (a vertex group and a control Empty), choose "
                        "a shape key for Shape Key Handles, or a Scale Region")
    # The volume term needs a barrier metric; the panel greys it out for ARAP.
    volume_stiffness = settings.volume_stiffness if settings.metric in ('LSD', 'IMR') else 0.0
    examples, example_rest, example_labels = example_poses.example_states(
        obj, mesh, embedding, frame, settings.metric.lower())
    arguments = dict(anchors=anchors, handles=groups or None, targets=targets or None,
                     metric=settings.metric.lower(), embedding=embedding,
                     volume_stiffness=volume_stiffness, tet_scale=tet_scale,
                     examples=examples, example_rest=example_rest,
                     include_rest=obj.tetdeform_learning.include_rest,
                     mode=settings.solver_mode, max_iterations=settings.max_iterations,
                     gradient_tolerance=settings.gradient_tolerance,
                     time_limit_seconds=settings.time_limit)
    return SolveInputs(mesh, frame, names, arguments, example_labels, skin)


def gather(obj, start=None, reads=None):
    """The api.Deformation of obj's current settings, in the solve frame (helpers.SolveFrame,
    kept as problem.solve_frame), with every problem as a UserError. start: the DeformResult
    of an earlier solve of the same bind (the previous frame of a bake, say) to warm-start from;
    its handles go on from where they were. reads: as for gather_inputs."""
    return gather_inputs(obj, reads).problem(start)
