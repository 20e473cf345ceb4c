# SPDX-License-Identifier: GPL-3.0-or-later
"""Operators: unbind, handle list editing, solve (modal, in a worker thread), add a bar (Bind
itself is binding.py). What they stand on is the shared floor: the stored bind's checks
(stored_bind), gathering a solve (gathering), writing its result and the worker job (results)."""
import bpy
import numpy as np
from bpy.props import BoolProperty, FloatVectorProperty, IntVectorProperty
from bpy.types import Operator
from mathutils import Matrix, Vector

from . import api, common, gathering, helpers, results, skinning
from .common import UserError


# --- operators ------------------------------------------------------------------------------


class OBJECT_OT_tetdeform_unbind(common.MeshOperator, Operator):
    """Forget the stored tet mesh of the object"""
    bl_idname = "object.tetdeform_unbind"
    bl_label = "Unbind"
    bl_options = {'REGISTER', 'UNDO'}

    def execute(self, context):
        obj = context.active_object
        if helpers.is_bound(obj):
            helpers.remove_bind(obj)
        return {'FINISHED'}


class OBJECT_OT_tetdeform_handle_add(common.MeshOperator, Operator):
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
            with common.object_mode(context):  # Edit-mode assignments reach the groups only then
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
            handle.made_empty = handle.control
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


class OBJECT_OT_tetdeform_handle_remove(common.MeshOperator, Operator):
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


class OBJECT_OT_tetdeform_handle_rest(common.MeshOperator, Operator):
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
        handle = settings.handles[settings.active_handle]
        if handle.bone and skinning.deforms(context.active_object, handle.control):
            self.report({'ERROR'}, f"'{handle.control.name}' deforms this mesh through its "
                                   "Armature modifier, so its bones move handles from the "
                                   "armature's rest pose (Pose Mode > Pose > Clear Transform "
                                   "to see it)")
            return {'CANCELLED'}
        try:
            helpers.record_rest(handle)
        except KeyError as error:
            self.report({'ERROR'}, f"The armature has no bone {error}: pick one of its bones")
            return {'CANCELLED'}
        return {'FINISHED'}


class OBJECT_OT_tetdeform_solve(common.MeshOperator, Operator):
    """Deform the bound mesh so the handles follow their controls; writes the result shape key.
    Esc cancels a running solve"""
    bl_idname = "object.tetdeform_solve"
    bl_label = "Solve"
    bl_options = {'REGISTER', 'UNDO'}
    writes_object = False

    def _prepare(self, context):
        obj = common.mesh_object(context, self.writes_object)
        with common.object_mode(context):
            context.view_layer.update()  # world matrices of controls moved by scripts
            return obj, gathering.gather(obj)

    def _finish(self, context, obj, problem, result):
        with common.object_mode(context):
            warning = results.apply_result(obj, problem, result)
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
        self._job = results.SolveJob(problem)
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
        return {'PASS_THROUGH'} if event.type in common.NAVIGATION else {'RUNNING_MODAL'}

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
