# SPDX-License-Identifier: GPL-3.0-or-later
"""The main panel of the "TetDeform" tab (bind, handles, scale region, solve, last solve);
each workflow has its own panel in its module, and panels.py holds what they all share."""
import bpy
from bpy.types import Panel, UIList

from . import animation_io, api, binding, common, helpers, panels, skinning, stored_bind


class OBJECT_UL_tetdeform_handles(UIList):
    def draw_item(self, _context, layout, _data, item, _icon, _active_data, _active_prop, _index):
        row = layout.row(align=True)
        row.label(text=item.vertex_group or "(no group)", icon='GROUP_VERTEX')
        missing = item.control is None or not item.control.users_scene
        row.alert = missing
        if missing:
            row.label(text="(no control)", icon='EMPTY_AXIS')
        elif item.control.type == 'ARMATURE' and item.bone:
            bone = common.current_bone(item)  # a renamed bone is followed: its new name
            row.alert = bone is None
            row.label(text=f"{item.control.name}: {bone or item.bone}", icon='BONE_DATA')
        else:
            row.label(text=item.control.name, icon='EMPTY_AXIS')


class VIEW3D_PT_tetdeform(panels.Sidebar, Panel):
    bl_label = "TetDeform"

    def draw(self, context):
        obj = context.active_object
        if not helpers.is_bound(obj):
            self.layout.label(text="Not bound", icon='UNLINKED')
            return
        problem = stored_bind.bind_problem_cached(obj)
        if problem is not None:
            column = self.layout.column(align=True)
            column.alert = True
            column.label(text="Stale bind", icon='ERROR')
            panels.message(column, problem, 'BLANK1')
            return
        kind, tets, _count = helpers.bind_summary(obj)
        self.layout.label(text=f"Bound: {tets} tets ({binding.KIND_LABELS[kind]})", icon='LINKED')
        if obj.data.users > 1:
            column = self.layout.column(align=True)
            column.alert = True
            panels.message(column, f"The mesh is shared by {obj.data.users} objects: make it "
                                   "single user to solve", 'ERROR')


class VIEW3D_PT_tetdeform_bind(panels.Sidebar, Panel):
    bl_label = "Bind"
    bl_parent_id = "VIEW3D_PT_tetdeform"

    def draw(self, context):
        layout = self.layout
        obj = context.active_object
        settings = obj.tetdeform
        panels.labelled(layout, "Bind", settings, "bind_mode")
        column = layout.column(align=True)
        if settings.bind_mode == 'VOXEL_CAGE':
            column.prop(settings, "cage_resolution")
        else:
            if settings.bind_mode == 'CAGE_OBJECT':
                panels.labelled(layout, "Cage", settings, "cage_object")
                column = layout.column(align=True)
            column.prop(settings, "quality")
            column.prop(settings, "max_volume", text="Max Vol.")
            column.prop(settings, "bind_time_limit")
        if settings.bind_mode != 'TETRAHEDRALIZE':
            layout.prop(settings, "smooth_surface")
        if settings.bind_mode == 'TETRAHEDRALIZE':
            cost = binding.MeshBindCost(obj)
            if cost.dense:  # before the minutes and gigabytes, the cage that avoids them
                column = layout.column(align=True)
                panels.message(column, cost.sentence(), 'INFO')
                column.prop_enum(settings, "bind_mode", 'VOXEL_CAGE', text="Use Voxel Cage")
        running = animation_io.running_status(obj, "object.tetdeform_bind")
        if running is not None:
            panels.message(layout, f"Binding {running}", 'TIME')
        row = layout.row(align=True)
        row.enabled = running is None
        row.operator("object.tetdeform_bind", icon='MOD_MESHDEFORM')
        row.operator("object.tetdeform_unbind", icon='X')


class VIEW3D_PT_tetdeform_handles(panels.Sidebar, Panel):
    bl_label = "Anchors & Handles"
    bl_parent_id = "VIEW3D_PT_tetdeform"

    def draw(self, context):
        layout = self.layout
        obj = context.active_object
        settings = obj.tetdeform
        panels.labelled(layout, "Anchors", settings, "anchor_group", (obj, "vertex_groups"))
        row = layout.row()
        row.template_list("OBJECT_UL_tetdeform_handles", "", settings, "handles", settings,
                          "active_handle", rows=3)
        column = row.column(align=True)
        column.operator("object.tetdeform_handle_add", text="", icon='ADD')
        column.operator("object.tetdeform_handle_remove", text="", icon='REMOVE')
        if 0 <= settings.active_handle < len(settings.handles):
            handle = settings.handles[settings.active_handle]
            panels.labelled(layout, "Group", handle, "vertex_group", (obj, "vertex_groups"))
            panels.labelled(layout, "Control", handle, "control")
            if handle.control is not None and handle.control.type == 'ARMATURE':
                panels.labelled(layout, "Bone", handle, "bone", (handle.control.data, "bones"))
            layout.operator("object.tetdeform_handle_rest", icon='ARMATURE_DATA')
        if obj.data.shape_keys is not None:
            panels.labelled(layout, "Key", settings, "handle_shape_key",
                            (obj.data.shape_keys, "key_blocks"))
        else:
            layout.label(text="Key handles: add shape keys", icon='SHAPEKEY_DATA')


class VIEW3D_PT_tetdeform_scale(panels.Sidebar, Panel):
    bl_label = "Scale Region"
    bl_parent_id = "VIEW3D_PT_tetdeform_handles"
    bl_options = {'DEFAULT_CLOSED'}

    def draw(self, context):
        layout = self.layout
        obj = context.active_object
        settings = obj.tetdeform
        panels.labelled(layout, "Region", settings, "scale_group", (obj, "vertex_groups"))
        layout.column(align=True).prop(settings, "scale_factors")
        panels.labelled(layout, "Axes", settings, "scale_axes")
        if settings.scale_axes == 'CONTROL':
            panels.labelled(layout, "Empty", settings, "scale_axes_object")


def _draw_corrective(layout, obj):
    """Says that the result will be a corrective under the object's Armature modifiers, or why
    it cannot be, before Solve is pressed."""
    try:
        armatures = skinning.armature_modifiers(obj)
    except ValueError as error:
        column = layout.column(align=True)
        column.alert = True
        message = str(error)
        panels.message(column, message[:1].upper() + message[1:], 'ERROR')
        return
    if armatures:
        names = ", ".join(f"'{m.name}'" for m in armatures)
        layout.label(text=f"A corrective under {names}", icon='ARMATURE_DATA')


class VIEW3D_PT_tetdeform_solve(panels.Sidebar, Panel):
    bl_label = "Solve"
    bl_parent_id = "VIEW3D_PT_tetdeform"

    def draw(self, context):
        layout = self.layout
        settings = context.active_object.tetdeform
        layout.row().prop(settings, "metric", expand=True)
        # The field has the sidebar's width to itself: beside the button its label was cut to
        # "Volum" at the default width.
        column = layout.column(align=True)
        column.active = settings.metric in ('LSD', 'IMR')
        column.prop(settings, "volume_stiffness")
        # One click to the paper's metric alone and back to the default (an undoable built-in).
        pure = settings.volume_stiffness == 0.0
        toggle = column.operator("wm.context_set_float", text=f"Pure {settings.metric}",
                                 depress=pure)
        toggle.data_path = "active_object.tetdeform.volume_stiffness"
        toggle.value = api.DEFAULT_VOLUME_STIFFNESS if pure else 0.0
        panels.labelled(layout, "Result", settings, "result_shape_key")
        layout.prop(settings, "use_heat_map")
        _draw_corrective(layout, context.active_object)
        layout.operator("object.tetdeform_solve", icon='PLAY')


class VIEW3D_PT_tetdeform_advanced(panels.Sidebar, Panel):
    bl_label = "Advanced"
    bl_parent_id = "VIEW3D_PT_tetdeform_solve"
    bl_options = {'DEFAULT_CLOSED'}

    def draw(self, context):
        layout = self.layout
        settings = context.active_object.tetdeform
        panels.labelled(layout, "Solver", settings, "solver_mode")
        column = layout.column(align=True)
        column.prop(settings, "max_iterations")
        column.prop(settings, "gradient_tolerance")
        column.prop(settings, "time_limit")


class VIEW3D_PT_tetdeform_stats(panels.Sidebar, Panel):
    bl_label = "Last Solve"
    bl_parent_id = "VIEW3D_PT_tetdeform_solve"

    @classmethod
    def poll(cls, context):
        return super().poll(context) and context.active_object.tetdeform.has_stats

    def draw(self, context):
        s = context.active_object.tetdeform
        layout = self.layout
        if s.stat_warning:
            column = layout.column(align=True)
            column.alert = True
            panels.message(column, s.stat_warning, 'ERROR')
        rows = (("Status", s.stat_status.replace("_", " ")),
                ("Iterations", f"{s.stat_iterations} in {s.stat_seconds:.3f} s"),
                ("Volume ratio", f"{s.stat_volume_ratio:.5f}"),
                ("Stretch", f"{s.stat_stretch:.5f}"),
                ("Min det J", f"{s.stat_min_det:.4g}"),
                ("Inverted tets", str(s.stat_inverted)),
                ("Handle error", f"{s.stat_handle_error:.3g}"))
        weights = context.active_object.tetdeform_learning.stat_weights
        if weights:
            rows += tuple(item.rsplit(" ", 1) for item in weights.split(", "))
        column = layout.column(align=True)
        for label, value in rows:
            split = column.split(factor=0.5)
            split.label(text=label)
            split.label(text=value)


_classes = (OBJECT_UL_tetdeform_handles, VIEW3D_PT_tetdeform, VIEW3D_PT_tetdeform_bind,
            VIEW3D_PT_tetdeform_handles, VIEW3D_PT_tetdeform_scale, VIEW3D_PT_tetdeform_solve,
            VIEW3D_PT_tetdeform_advanced, VIEW3D_PT_tetdeform_stats)


def register():
    for cls in _classes:
        bpy.utils.register_class(cls)


def unregister():
    for cls in reversed(_classes):
        bpy.utils.unregister_class(cls)
