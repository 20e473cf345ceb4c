# SPDX-License-Identifier: GPL-3.0-or-later
"""Operators: unbind, handle list editing, solve (modal, in a worker thread), add a bar; the checks
of a stored bind and the gathering of a solve (Bind itself is binding.py)."""
import contextlib
import threading

import bpy
import numpy as np
from bpy.props import BoolProperty, FloatVectorProperty, IntVectorProperty
from bpy.types import Operator
from mathutils import Matrix, Vector

from . import api, helpers, regions

# Events a running solve lets through, so that the view can still be navigated.
_NAVIGATION = {'MIDDLEMOUSE', 'WHEELUPMOUSE', 'WHEELDOWNMOUSE', 'TRACKPADPAN', 'TRACKPADZOOM',
               'MOUSEMOVE', 'INBETWEEN_MOUSEMOVE'}
# Relative to the bounding-box diagonal: moves below this are no move, rest edits above it stale.
_TOLERANCE = 1e-6
# Handle vertices are grouped by weight to this precision (each level is one constraint group).
_WEIGHT_LEVELS = 1000
# Anchor vertices are those with at least this weight in the anchor group.
ANCHOR_WEIGHT = 0.5
# A result past these is reported as far outside normal distortion (a typo'd control, say).
VOLUME_RATIO_LIMITS = (0.5, 2.0)
STRETCH_LIMIT = 2.0


class UserError(Exception):
    """A problem the user can fix; operators report its message as it is. object_name: the
    object it is about, for an operator working on several."""

    def __init__(self, message, object_name=None):
        super().__init__(message)
        self.object_name = object_name


def _diagonal(points):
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


def _mesh_object(context):
    return checked_mesh_object(context.active_object)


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


def _check_finite(obj, points, what):
    bad = helpers.first_non_finite(points)
    if bad is not None:
        raise UserError(f"Vertex {bad} of {what} has a coordinate that is not a number "
                        f"({tuple(points[bad].tolist())}): fix or delete it in Edit Mode first")


def _solve_frame(obj):
    try:
        return helpers.SolveFrame(obj)
    except ValueError as error:
        message = str(error)
        raise UserError(message[:1].upper() + message[1:]) from None


# --- the stored bind -------------------------------------------------------------------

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
    _check_finite(obj, rest, f"'{obj.name}'")
    bound = embedding.apply(tet_mesh.vertices) if embedding is not None else \
        tet_mesh.vertices[:count]
    moved = float(np.abs(bound - rest).max()) if count else 0.0
    if not moved <= 10 * _TOLERANCE * max(_diagonal(rest), 1e-12):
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


# --- gathering a solve ----------------------------------------------------------------------

def _group_members(obj, name, role):
    """(indices, weights) of the vertices in the group, refused when missing or empty."""
    if name not in obj.vertex_groups:
        raise UserError(f"The {role} vertex group '{name}' does not exist on '{obj.name}'")
    members, weights = helpers.vertex_group_weights(obj, name)
    if len(members) == 0:
        raise UserError(f"The {role} vertex group '{name}' is empty: assign vertices to it in "
                        "Edit Mode")
    return members, weights


class Reads:
    """What gather() reads from an object: its checked bind, the bind's tet mesh in the solve
    frame and its vertex groups."""

    def bind(self, obj):
        return load_current_bind(obj)

    def solve_mesh(self, _obj, frame, object_mesh):
        return frame.tet_mesh(object_mesh)

    def group(self, obj, name, role):
        return _group_members(obj, name, role)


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

    def group(self, obj, name, role):
        return self._once(("group", obj.as_pointer(), name),
                          lambda: super(CachedReads, self).group(obj, name, role))


def _control_motion(obj, handle):
    """helpers.handle_transform of the handle, refused when its control is missing, deleted,
    names a missing bone, or mirrors or flattens the handle."""
    name = handle.vertex_group
    control = handle.control
    if control is None:
        raise UserError(f"Handle '{name}' has no control object: pick an Empty, or an armature "
                        "and one of its bones")
    if not control.users_scene:  # deleted (X) but kept alive by the handle's pointer
        raise UserError(f"The control '{control.name}' of handle '{name}' is in no scene (was it "
                        "deleted?): pick another control")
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
        motion = _control_motion(obj, handle)
        members, weights = reads.group(obj, handle.vertex_group, "handle")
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
    _check_finite(obj, positions, f"the shape key '{name}'")
    moved = np.flatnonzero(np.linalg.norm(positions - rest, axis=1) > _TOLERANCE * _diagonal(rest))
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
    members, weights = reads.group(obj, settings.scale_group, "scale region")
    painted = np.zeros(len(obj.data.vertices))
    painted[members] = weights
    on_tets = regions.tet_vertex_weights(mesh, painted, embedding)
    return api.region_scale(mesh, on_tets, tuple(settings.scale_factors),
                            frame=_scale_axes(obj, frame))


def _check_result_key(obj):
    name = obj.tetdeform.result_shape_key
    keys = obj.data.shape_keys
    if not name or (keys is not None and keys.reference_key.name == name):
        raise UserError("Choose a result shape key name other than the Basis key's")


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

    def __init__(self, mesh, frame, names, arguments, example_labels):
        self.mesh, self.frame, self.names = mesh, frame, names
        self.arguments, self.example_labels = arguments, example_labels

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
        return problem


def gather_inputs(obj, reads=None):
    """The SolveInputs of obj's current settings at the current frame, with every problem as a
    UserError. reads: a CachedReads shared by a sequence of calls (default: read everything
    now)."""
    settings = obj.tetdeform
    reads = reads or Reads()
    _check_result_key(obj)
    object_mesh, embedding, rest = reads.bind(obj)
    frame = _solve_frame(obj)
    mesh = reads.solve_mesh(obj, frame, object_mesh)
    anchors = None
    if settings.anchor_group:
        members, weights = reads.group(obj, settings.anchor_group, "anchor")
        anchors = members[weights >= ANCHOR_WEIGHT]
    names, groups, targets = object_handles(obj, frame, rest, reads)
    if settings.handle_shape_key:
        vertices, positions = _shape_key_handles(obj, rest)
        names.append(f"the shape key '{settings.handle_shape_key}'")
        groups.append(vertices)
        targets.append(frame.points(positions))
    tet_scale = (_scale_region(obj, frame, mesh, embedding, reads) if settings.scale_group
                 else None)
    if not groups and tet_scale is None:
        raise UserError("No handles: add a handle (a vertex group and a control Empty), choose "
                        "a shape key for Shape Key Handles, or a Scale Region")
    # The volume term needs a barrier metric; the panel greys it out for ARAP.
    volume_stiffness = settings.volume_stiffness if settings.metric in ('LSD', 'IMR') else 0.0
    from . import learning  # it builds on this module
    examples, example_rest, example_labels = learning.examples(obj, mesh, embedding, frame,
                                                               settings.metric.lower())
    arguments = dict(anchors=anchors, handles=groups or None, targets=targets or None,
                     metric=settings.metric.lower(), embedding=embedding,
                     volume_stiffness=volume_stiffness, tet_scale=tet_scale,
                     examples=examples, example_rest=example_rest,
                     include_rest=obj.tetdeform_learning.include_rest,
                     mode=settings.solver_mode, max_iterations=settings.max_iterations,
                     gradient_tolerance=settings.gradient_tolerance,
                     time_limit_seconds=settings.time_limit)
    return SolveInputs(mesh, frame, names, arguments, example_labels)


def gather(obj, start=None, reads=None):
    """The api.Deformation of obj's current settings, in the solve frame (helpers.SolveFrame,
    kept as problem.solve_frame), with every problem as a UserError. start: the DeformResult
    of an earlier solve of the same bind (the previous frame of a bake, say) to warm-start from;
    its handles go on from where they were. reads: as for gather_inputs."""
    return gather_inputs(obj, reads).problem(start)


# --- applying a result ----------------------------------------------------------------------

def _check_result(result):
    """Refuses a result that is not the deformation asked for, saying what stopped it."""
    stats, options = result.stats, result.problem.options
    status = stats["status"]
    short = (f"the handles stopped {stats['handle_error']:.3g} from their targets after "
             f"{stats['iterations']} iterations")
    if status == "cancelled":
        raise UserError("The solve was cancelled; the mesh is unchanged")
    if status == "unreachable":
        raise UserError(f"Unreachable target: {stats['message']} ({short}). Move the controls "
                        "less far, anchor fewer vertices or bind with more tets; the mesh is "
                        "unchanged")
    if result.ok:
        return
    if status == "time_limit":
        raise UserError(f"Stopped by the Time Limit ({options.time_limit_seconds:g} s) before "
                        f"the handles got there: {short}. Raise Time Limit under Advanced (0: no "
                        "limit); the mesh is unchanged")
    if status == "iteration_limit":
        raise UserError(f"Stopped by Max Iterations ({options.max_iterations}) before the "
                        f"handles got there: {short}. Raise Max Iterations under Advanced; the "
                        "mesh is unchanged")
    raise UserError(f"The solve ended '{status}' short of the targets: {short}; the mesh is "
                    "unchanged")


def result_warning(stats):
    """A sentence when an accepted result is far outside normal distortion, else ''."""
    problems = []
    if stats["inverted"]:
        problems.append(f"{stats['inverted']} inverted tets")
    low, high = VOLUME_RATIO_LIMITS
    if not low <= stats["volume_ratio"] <= high:
        problems.append(f"volume ratio {stats['volume_ratio']:.3g}")
    if stats["stretch"] > STRETCH_LIMIT:
        problems.append(f"stretch {stats['stretch']:.3g}")
    if stats["status"] != "converged":
        problems.append(f"not converged ({stats['status'].replace('_', ' ')})")
    return ("Check the result: " + ", ".join(problems)) if problems else ""


def _store_stats(settings, stats):
    settings.has_stats = True
    settings.stat_status = stats["status"]
    settings.stat_iterations = stats["iterations"]
    settings.stat_seconds = stats["seconds"]
    settings.stat_volume_ratio = stats["volume_ratio"]
    settings.stat_stretch = stats["stretch"]
    settings.stat_min_det = stats["min_det"]
    settings.stat_inverted = stats["inverted"]
    settings.stat_handle_error = stats["handle_error"]
    settings.stat_warning = result_warning(stats)


def result_object_points(obj, result):
    """(#V, 3) object-space positions of obj's vertices in an accepted result: what a shape key
    holds."""
    count = len(obj.data.vertices)
    return result.problem.solve_frame.object_points(result.points[:count])


def apply_result(obj, problem, result):
    """Writes an accepted result as the result shape key (and heat map), and its figures;
    returns the warning sentence of result_warning ('' for a normal result)."""
    _check_result(result)
    settings = obj.tetdeform
    count = len(obj.data.vertices)
    helpers.write_shape_key(obj, settings.result_shape_key, result_object_points(obj, result))
    if settings.handle_shape_key:  # the result already contains the key's motion: show it once
        obj.data.shape_keys.key_blocks[settings.handle_shape_key].value = 0.0
    if settings.use_heat_map:
        distortion = api.vertex_distortion(problem.mesh, result.tet_energy, problem.metric,
                                           problem.embedding)
        helpers.write_heat_map(obj.data, distortion[:count])
    _store_stats(settings, result.stats)
    from . import learning
    learning.store_weights(obj, result)
    return settings.stat_warning


class WorkerJob:
    """work(cancel) run on a worker thread, cancel being an api.CancelToken. Nothing of bpy is
    touched there: what it needs is read before and its outcome applied after, on Blender's main
    thread. start, done, cancel and outcome are what animation_io.ModalJobs drives."""

    def __init__(self, work, name):
        self.iteration = 0
        self._work = work
        self._cancel = api.CancelToken()
        self._result = None
        self._error = None
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)

    def start(self):
        self._thread.start()

    def _run(self):
        try:
            self._result = self._work(self._cancel)
        except Exception as error:  # handed to the main thread by outcome()
            self._error = error

    @property
    def done(self):
        return not self._thread.is_alive()

    def cancel(self):
        """Stops the work at its next check of the token and waits for the thread."""
        self._cancel.cancel()
        self._thread.join()

    def outcome(self):
        """What work returned, once the thread has ended; raises what it raised."""
        self._thread.join()
        if self._error is not None:
            raise self._error
        return self._result


class SolveJob(WorkerJob):
    """A Deformation solved on a worker thread (its DeformResult is the outcome), or anything
    with its solve(progress, cancel), such as a bake's frames."""

    def __init__(self, problem):
        super().__init__(lambda cancel: problem.solve(progress=self._progress, cancel=cancel),
                         "tetdeform solve")
        self.problem = problem

    def _progress(self, iteration, _energy):
        self.iteration = iteration
        return True


# --- operators ------------------------------------------------------------------------------

class _MeshOperator:
    @classmethod
    def poll(cls, context):
        return helpers.is_mesh_object(context.active_object)


class OBJECT_OT_tetdeform_unbind(_MeshOperator, Operator):
    """Forget the stored tet mesh of the object"""
    bl_idname = "object.tetdeform_unbind"
    bl_label = "Unbind"
    bl_options = {'REGISTER', 'UNDO'}

    def execute(self, context):
        obj = context.active_object
        if helpers.is_bound(obj):
            helpers.remove_bind(obj)
        return {'FINISHED'}


class OBJECT_OT_tetdeform_handle_add(_MeshOperator, Operator):
    """Add a handle for the active vertex group, driven by a new Empty at its center"""
    bl_idname = "object.tetdeform_handle_add"
    bl_label = "Add Handle"
    bl_options = {'REGISTER', 'UNDO'}

    create_empty: BoolProperty(name="Create Empty", default=True,
                               description="Add an Empty at the group's center as the control")

    def execute(self, context):
        obj = context.active_object
        settings = obj.tetdeform
        group = obj.vertex_groups.active
        try:
            if group is None:
                raise UserError(f"'{obj.name}' has no vertex group: make one of the vertices the "
                                "handle moves (Object Data > Vertex Groups), then Add Handle")
            if group.name == settings.anchor_group:
                raise UserError(f"The active vertex group '{group.name}' holds the anchors: make "
                                "the handle's own group active")
            with object_mode(context):  # Edit-mode assignments reach the groups only then
                members = helpers.vertex_group_members(obj, group.name)
            if len(members) == 0:
                raise UserError(f"The vertex group '{group.name}' is empty: assign the handle's "
                                "vertices to it in Edit Mode")
        except UserError as error:
            self.report({'ERROR'}, str(error))
            return {'CANCELLED'}
        handle = settings.handles.add()
        settings.active_handle = len(settings.handles) - 1
        handle.vertex_group = group.name
        if self.create_empty:
            center = helpers.vertex_positions(obj.data)[members].mean(axis=0)
            handle.control = self._empty_at(context, obj, f"{obj.name} {group.name}", center)
        return {'FINISHED'}

    @staticmethod
    def _empty_at(context, obj, name, local_center):
        empty = bpy.data.objects.new(name, None)
        empty.empty_display_type = 'SPHERE'
        empty.empty_display_size = 0.25 * max(obj.dimensions)
        # Set as a matrix (not a location) so that matrix_world is valid at once: assigning the
        # control below records it as the bind matrix before any depsgraph update.
        empty.matrix_world = Matrix.Translation(obj.matrix_world @ Vector(local_center))
        context.collection.objects.link(empty)
        return empty


class OBJECT_OT_tetdeform_handle_remove(_MeshOperator, Operator):
    """Remove the active handle (its control object is kept)"""
    bl_idname = "object.tetdeform_handle_remove"
    bl_label = "Remove Handle"
    bl_options = {'REGISTER', 'UNDO'}

    def execute(self, context):
        settings = context.active_object.tetdeform
        if 0 <= settings.active_handle < len(settings.handles):
            settings.handles.remove(settings.active_handle)
            settings.active_handle = max(0, settings.active_handle - 1)
        return {'FINISHED'}


class OBJECT_OT_tetdeform_handle_rest(_MeshOperator, Operator):
    """Make the active handle's control pose its rest pose: the handle then moves relative to
    where the control is now"""
    bl_idname = "object.tetdeform_handle_rest"
    bl_label = "Rest Pose"
    bl_options = {'REGISTER', 'UNDO'}

    def execute(self, context):
        settings = context.active_object.tetdeform
        if not 0 <= settings.active_handle < len(settings.handles) or \
                settings.handles[settings.active_handle].control is None:
            self.report({'ERROR'}, "Pick a handle with a control first")
            return {'CANCELLED'}
        try:
            helpers.record_rest(settings.handles[settings.active_handle])
        except KeyError as error:
            self.report({'ERROR'}, f"The armature has no bone {error}: pick one of its bones")
            return {'CANCELLED'}
        return {'FINISHED'}


class OBJECT_OT_tetdeform_solve(_MeshOperator, Operator):
    """Deform the bound mesh so the handles follow their controls; writes the result shape key.
    Esc cancels a running solve"""
    bl_idname = "object.tetdeform_solve"
    bl_label = "Solve"
    bl_options = {'REGISTER', 'UNDO'}

    def _prepare(self, context):
        obj = _mesh_object(context)
        with object_mode(context):
            context.view_layer.update()  # world matrices of controls moved by scripts
            return obj, gather(obj)

    def _finish(self, context, obj, problem, result):
        with object_mode(context):
            warning = apply_result(obj, problem, result)
        s = result.stats
        self.report({'INFO'}, f"TetDeform: {s['iterations']} iterations, {s['seconds']:.2f} s, "
                              f"volume ratio {s['volume_ratio']:.4f}, "
                              f"{s['inverted']} inverted tets")
        if warning:
            self.report({'WARNING'}, warning)

    def execute(self, context):
        # Synchronous: scripts, redo and background mode.
        wm = context.window_manager
        try:
            obj, problem = self._prepare(context)
            wm.progress_begin(0, problem.options.max_iterations)
            try:
                result = problem.solve(progress=lambda iteration, _e: wm.progress_update(iteration))
            finally:
                wm.progress_end()
            self._finish(context, obj, problem, result)
        except (UserError, ValueError, RuntimeError) as error:
            self.report({'ERROR'}, str(error))
            return {'CANCELLED'}
        return {'FINISHED'}

    def invoke(self, context, _event):
        if context.window is None:
            return self.execute(context)
        try:
            obj, problem = self._prepare(context)
        except UserError as error:
            self.report({'ERROR'}, str(error))
            return {'CANCELLED'}
        self._object_name = obj.name
        self._job = SolveJob(problem)
        self._job.start()
        wm = context.window_manager
        wm.progress_begin(0, problem.options.max_iterations)
        self._timer = wm.event_timer_add(0.1, window=context.window)
        wm.modal_handler_add(self)
        context.workspace.status_text_set("TetDeform: solving... Esc to cancel")
        return {'RUNNING_MODAL'}

    def _end(self, context):
        wm = context.window_manager
        wm.event_timer_remove(self._timer)
        wm.progress_end()
        context.workspace.status_text_set(None)

    def modal(self, context, event):
        if event.type == 'ESC':
            self._job.cancel()
            self._end(context)
            self.report({'WARNING'}, "Solve cancelled: the mesh is unchanged")
            return {'CANCELLED'}
        if event.type == 'TIMER':
            context.window_manager.progress_update(self._job.iteration)
            if self._job.done:
                return self._complete(context)
        return {'PASS_THROUGH'} if event.type in _NAVIGATION else {'RUNNING_MODAL'}

    def _complete(self, context):
        self._end(context)
        obj = bpy.data.objects.get(self._object_name)
        try:
            if obj is None:
                raise UserError(f"'{self._object_name}' was deleted during the solve")
            self._finish(context, obj, self._job.problem, self._job.outcome())
        except (UserError, ValueError, RuntimeError) as error:
            self.report({'ERROR'}, str(error))
            return {'CANCELLED'}
        return {'FINISHED'}


class MESH_OT_tetdeform_bar_add(Operator):
    """Add a bar made of a grid of cubes, to try deformations on"""
    bl_idname = "mesh.tetdeform_bar_add"
    bl_label = "TetDeform Bar"
    bl_options = {'REGISTER', 'UNDO'}

    cells: IntVectorProperty(name="Cells", size=3, default=(4, 4, 16), min=1, soft_max=64)
    size: FloatVectorProperty(name="Size", size=3, default=(1.0, 1.0, 4.0), min=0.001,
                              subtype='XYZ', unit='LENGTH')

    def execute(self, context):
        tet_mesh = api.bar(tuple(self.cells), tuple(self.size))
        faces = api.boundary_faces(tet_mesh.tets)
        used = np.unique(faces)
        remap = np.zeros(tet_mesh.num_vertices, dtype=np.int64)
        remap[used] = np.arange(len(used))
        # Centred in x and y, standing on z = 0.
        vertices = tet_mesh.vertices[used] - (0.5 * self.size[0], 0.5 * self.size[1], 0.0)
        mesh = bpy.data.meshes.new("Bar")
        mesh.from_pydata(vertices.tolist(), [], remap[faces].tolist())
        mesh.validate()
        obj = bpy.data.objects.new("Bar", mesh)
        obj.location = context.scene.cursor.location
        context.collection.objects.link(obj)
        for other in context.selected_objects:
            other.select_set(False)
        obj.select_set(True)
        context.view_layer.objects.active = obj
        return {'FINISHED'}


def _add_bar_menu(self, _context):
    self.layout.operator(MESH_OT_tetdeform_bar_add.bl_idname, icon='MESH_CUBE')


_classes = (OBJECT_OT_tetdeform_unbind, OBJECT_OT_tetdeform_handle_add,
            OBJECT_OT_tetdeform_handle_remove, OBJECT_OT_tetdeform_handle_rest,
            OBJECT_OT_tetdeform_solve, MESH_OT_tetdeform_bar_add)


def register():
    for cls in _classes:
        bpy.utils.register_class(cls)
    bpy.types.VIEW3D_MT_mesh_add.append(_add_bar_menu)


def unregister():
    bpy.types.VIEW3D_MT_mesh_add.remove(_add_bar_menu)
    for cls in reversed(_classes):
        bpy.utils.unregister_class(cls)
