# SPDX-License-Identifier: GPL-3.0-or-later
"""Operators: bind, unbind, handle list editing, solve (modal, in a worker thread), add a bar."""
import threading

import bpy
import numpy as np
from bpy.props import BoolProperty, FloatVectorProperty, IntVectorProperty
from bpy.types import Operator
from mathutils import Matrix, Vector

from . import api, helpers

# Events a running solve lets through, so that the view can still be navigated.
_NAVIGATION = {'MIDDLEMOUSE', 'WHEELUPMOUSE', 'WHEELDOWNMOUSE', 'TRACKPADPAN', 'TRACKPADZOOM',
               'MOUSEMOVE', 'INBETWEEN_MOUSEMOVE'}
# Relative to the bounding-box diagonal: moves below this are no move, rest edits above it stale.
_TOLERANCE = 1e-6


class UserError(Exception):
    """A problem the user can fix; operators report its message as it is."""


def _diagonal(points):
    return float(np.linalg.norm(points.max(axis=0) - points.min(axis=0))) if len(points) else 0.0


def _ensure_object_mode(obj):
    # Edit-mode changes (e.g. to a shape key) live in the edit mesh until Object Mode loads them.
    if obj.mode != 'OBJECT':
        bpy.ops.object.mode_set(mode='OBJECT')


def _mesh_object(context):
    obj = context.active_object
    if not helpers.is_mesh_object(obj):
        raise UserError("Select a mesh object first")
    return obj


# --- bind -----------------------------------------------------------------------------------

def _tetrahedralize_object(obj, settings, V, F):
    report = api.check_surface(V, F)
    if not report.ok:
        raise UserError(f"'{obj.name}' cannot be filled with tets: {report.message}. "
                        "Bind it with a cage instead: set Bind to Voxel Cage or Cage Object")
    return api.tetrahedralize(V, F, quality=settings.quality,
                              max_relative_volume=settings.max_volume)


def _user_cage(obj, settings):
    cage = settings.cage_object
    if cage is None:
        raise UserError("Choose the cage object, or set Bind to Voxel Cage")
    if cage == obj:
        raise UserError("The cage must be another object than the one it deforms")
    CV, CF = helpers.surface_in_space_of(obj, cage)
    try:
        return api.cage(CV, CF, kind="user", quality=settings.quality,
                        max_relative_volume=settings.max_volume)
    except ValueError as error:
        raise UserError(f"The cage object '{cage.name}' cannot be used: {error}") from None


def bind(obj):
    """Builds the tet mesh (or cage and embedding) of obj and stores it with the object."""
    settings = obj.tetdeform
    V, F = helpers.object_surface(obj)
    if len(F) == 0:
        raise UserError(f"'{obj.name}' has no faces to bind")
    embedding = None
    if settings.bind_mode == 'TETRAHEDRALIZE':
        tet_mesh = _tetrahedralize_object(obj, settings, V, F)
    else:
        if settings.bind_mode == 'VOXEL_CAGE':
            tet_mesh = api.cage(V, F, kind="voxel", resolution=settings.cage_resolution)
        else:
            tet_mesh = _user_cage(obj, settings)
        embedding = api.embed(tet_mesh, V)
    helpers.store_bind(obj, settings.bind_mode, tet_mesh, embedding)
    for handle in settings.handles:  # handles move relative to their controls as of now
        if handle.control is not None:
            handle.bind_matrix = handle.control.matrix_world
    return tet_mesh, embedding


# --- gathering a solve ----------------------------------------------------------------------

def _load_current_bind(obj):
    """The stored bind, refused when the mesh changed since (never deform with a stale one)."""
    if not helpers.is_bound(obj):
        raise UserError(f"'{obj.name}' is not bound: press Bind first")
    _kind, tet_mesh, embedding, count = helpers.load_bind(obj)
    rest = helpers.vertex_positions(obj.data)
    if len(rest) != count:
        raise UserError(f"The bind is stale: '{obj.name}' had {count} vertices when it was bound "
                        f"and has {len(rest)} now. Press Bind again")
    if embedding is not None:
        bound = embedding.apply(tet_mesh.vertices)
    else:
        bound = tet_mesh.vertices[:count]
    moved = float(np.abs(bound - rest).max()) if count else 0.0
    if moved > 10 * _TOLERANCE * max(_diagonal(rest), 1e-12):
        raise UserError(f"The bind is stale: the vertices of '{obj.name}' were moved since it was "
                        "bound (edit shapes in a shape key instead). Press Bind again")
    return tet_mesh, embedding, rest


def _group_members(obj, name, role):
    if name not in obj.vertex_groups:
        raise UserError(f"The {role} vertex group '{name}' does not exist on '{obj.name}'")
    members = helpers.vertex_group_members(obj, name)
    if len(members) == 0:
        raise UserError(f"The {role} vertex group '{name}' is empty: assign vertices to it in "
                        "Edit Mode")
    return members


def _object_handles(obj):
    """(names, vertex arrays, 4x4 transforms) of the handles driven by control objects."""
    names, groups, transforms = [], [], []
    for number, handle in enumerate(obj.tetdeform.handles, start=1):
        if not handle.vertex_group:
            raise UserError(f"Handle {number} has no vertex group")
        if handle.control is None:
            raise UserError(f"Handle '{handle.vertex_group}' has no control object: pick an Empty")
        names.append(f"the handle '{handle.vertex_group}'")
        groups.append(_group_members(obj, handle.vertex_group, "handle"))
        transforms.append(helpers.handle_transform(obj, handle))
    return names, groups, transforms


def _shape_key_handles(obj, rest):
    """(vertices, targets) of the vertices moved in the handle shape key."""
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
    moved = np.flatnonzero(np.linalg.norm(positions - rest, axis=1) > _TOLERANCE * _diagonal(rest))
    if len(moved) == 0:
        raise UserError(f"No vertex is moved in the shape key '{name}': move the handle vertices "
                        "in that key in Edit Mode")
    return moved.astype(np.int32), positions[moved]


def _check_result_key(obj):
    name = obj.tetdeform.result_shape_key
    keys = obj.data.shape_keys
    if not name or (keys is not None and keys.reference_key.name == name):
        raise UserError("Choose a result shape key name other than the Basis key's")


def gather(obj):
    """The api.Deformation of obj's current settings, with every problem as a UserError."""
    settings = obj.tetdeform
    _check_result_key(obj)
    tet_mesh, embedding, rest = _load_current_bind(obj)
    anchors = None
    if settings.anchor_group:
        anchors = _group_members(obj, settings.anchor_group, "anchor")
    names, groups, targets = _object_handles(obj)
    if settings.handle_shape_key:
        vertices, positions = _shape_key_handles(obj, rest)
        names.append(f"the shape key '{settings.handle_shape_key}'")
        groups.append(vertices)
        targets.append(positions)
    if not groups:
        raise UserError("No handles: add a handle (a vertex group and a control Empty) or choose "
                        "a shape key for Shape Key Handles")
    try:
        return api.Deformation(tet_mesh, anchors, groups, targets, settings.metric.lower(),
                               embedding=embedding, handle_names=names,
                               mode=settings.solver_mode, max_iterations=settings.max_iterations,
                               gradient_tolerance=settings.gradient_tolerance,
                               time_limit_seconds=settings.time_limit)
    except ValueError as error:
        message = str(error)
        raise UserError(message[:1].upper() + message[1:]) from None


# --- applying a result ----------------------------------------------------------------------

def _check_result(result):
    stats = result.stats
    if stats["status"] == "cancelled":
        raise UserError("The solve was cancelled; the mesh is unchanged")
    if stats["status"] == "unreachable":
        raise UserError(f"Unreachable target: {stats['message']} (handle error "
                        f"{stats['handle_error']:.3g}). Move the controls less far, anchor fewer "
                        "vertices or bind with more tets; the mesh is unchanged")
    if not result.ok:
        raise UserError(f"Unreachable target within {stats['iterations']} iterations: the handles "
                        f"stopped {stats['handle_error']:.3g} from their targets without inverting "
                        "a tet. Move the controls less far, or raise Max Iterations or the Time "
                        "Limit under Advanced; the mesh is unchanged")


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


def apply_result(obj, problem, result):
    """Writes an accepted result as the result shape key (and heat map), and its figures."""
    _check_result(result)
    settings = obj.tetdeform
    count = len(obj.data.vertices)
    helpers.write_shape_key(obj, settings.result_shape_key, result.points[:count])
    if settings.handle_shape_key:  # the result already contains the key's motion: show it once
        obj.data.shape_keys.key_blocks[settings.handle_shape_key].value = 0.0
    if settings.use_heat_map:
        distortion = api.vertex_distortion(problem.mesh, result.tet_energy, problem.metric,
                                           problem.embedding)
        helpers.write_heat_map(obj.data, distortion[:count])
    _store_stats(settings, result.stats)


class SolveJob:
    """A Deformation solved on a worker thread. Nothing of bpy is touched there: the problem is
    gathered before and the result applied after, on Blender's main thread."""

    def __init__(self, problem):
        self.problem = problem
        self.iteration = 0
        self._cancel = api.CancelToken()
        self._result = None
        self._error = None
        self._thread = threading.Thread(target=self._run, name="tetdeform solve", daemon=True)

    def start(self):
        self._thread.start()

    def _run(self):
        try:
            self._result = self.problem.solve(progress=self._progress, cancel=self._cancel)
        except Exception as error:  # handed to the main thread by outcome()
            self._error = error

    def _progress(self, iteration, _energy):
        self.iteration = iteration
        return True

    @property
    def done(self):
        return not self._thread.is_alive()

    def cancel(self):
        """Stops the solve at its next iteration and waits for the thread."""
        self._cancel.cancel()
        self._thread.join()

    def outcome(self):
        """The DeformResult, once the thread has ended; raises what the solve raised."""
        self._thread.join()
        if self._error is not None:
            raise self._error
        return self._result


# --- operators ------------------------------------------------------------------------------

class _MeshOperator:
    @classmethod
    def poll(cls, context):
        return helpers.is_mesh_object(context.active_object)


class OBJECT_OT_tetdeform_bind(_MeshOperator, Operator):
    """Fill the mesh with tets, or build a cage and embed the mesh in it"""
    bl_idname = "object.tetdeform_bind"
    bl_label = "Bind"
    bl_options = {'REGISTER', 'UNDO'}

    def execute(self, context):
        try:
            obj = _mesh_object(context)
            _ensure_object_mode(obj)
            tet_mesh, embedding = bind(obj)
        except (UserError, ValueError, RuntimeError) as error:
            self.report({'ERROR'}, str(error))
            return {'CANCELLED'}
        outside = embedding.outside if embedding is not None else 0
        where = f", {outside} vertices outside the cage (extrapolated)" if outside else ""
        self.report({'INFO'}, f"Bound '{obj.name}': {tet_mesh.num_tets} tets, "
                              f"{tet_mesh.num_vertices} tet vertices{where}")
        return {'FINISHED'}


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
        handle = settings.handles.add()
        settings.active_handle = len(settings.handles) - 1
        group = obj.vertex_groups.active
        if group is None or group.name == settings.anchor_group:
            return {'FINISHED'}
        handle.vertex_group = group.name
        members = helpers.vertex_group_members(obj, group.name)
        if self.create_empty and len(members):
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


class OBJECT_OT_tetdeform_solve(_MeshOperator, Operator):
    """Deform the bound mesh so the handles follow their controls; writes the result shape key.
    Esc cancels a running solve"""
    bl_idname = "object.tetdeform_solve"
    bl_label = "Solve"
    bl_options = {'REGISTER', 'UNDO'}

    def _prepare(self, context):
        obj = _mesh_object(context)
        _ensure_object_mode(obj)
        context.view_layer.update()  # world matrices of controls moved by scripts
        return obj, gather(obj)

    def _finish(self, obj, problem, result):
        apply_result(obj, problem, result)
        s = result.stats
        self.report({'INFO'}, f"TetDeform: {s['iterations']} iterations, {s['seconds']:.2f} s, "
                              f"volume ratio {s['volume_ratio']:.4f}, "
                              f"{s['inverted']} inverted tets")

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
            self._finish(obj, problem, result)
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
            self._finish(obj, self._job.problem, self._job.outcome())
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


_classes = (OBJECT_OT_tetdeform_bind, OBJECT_OT_tetdeform_unbind, OBJECT_OT_tetdeform_handle_add,
            OBJECT_OT_tetdeform_handle_remove, OBJECT_OT_tetdeform_solve, MESH_OT_tetdeform_bar_add)


def register():
    for cls in _classes:
        bpy.utils.register_class(cls)
    bpy.types.VIEW3D_MT_mesh_add.append(_add_bar_menu)


def unregister():
    bpy.types.VIEW3D_MT_mesh_add.remove(_add_bar_menu)
    for cls in reversed(_classes):
        bpy.utils.unregister_class(cls)
