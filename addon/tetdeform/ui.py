# SPDX-License-Identifier: GPL-3.0-or-later
"""The "TetDeform" tab of the 3D viewport sidebar."""
import bpy
from bpy.types import Panel, UIList

from . import helpers

_KIND_LABELS = {'TETRAHEDRALIZE': "mesh", 'VOXEL_CAGE': "voxel cage", 'CAGE_OBJECT': "cage object"}


class OBJECT_UL_tetdeform_handles(UIList):
    def draw_item(self, _context, layout, _data, item, _icon, _active_data, _active_prop, _index):
        row = layout.row(align=True)
        row.label(text=item.vertex_group or "(no group)", icon='GROUP_VERTEX')
        row.label(text=item.control.name if item.control else "(no control)", icon='EMPTY_AXIS')


class _Sidebar:
    bl_space_type = 'VIEW_3D'
    bl_region_type = 'UI'
    bl_category = "TetDeform"

    @classmethod
    def poll(cls, context):
        return helpers.is_mesh_object(context.active_object)


class VIEW3D_PT_tetdeform(_Sidebar, Panel):
    bl_label = "TetDeform"

    def draw(self, context):
        obj = context.active_object
        if not helpers.is_bound(obj):
            self.layout.label(text="Not bound", icon='UNLINKED')
            return
        kind, tets, count = helpers.bind_summary(obj)
        if count != len(obj.data.vertices):
            self.layout.alert = True
            self.layout.label(text=f"Stale bind: {count} vertices then, "
                                   f"{len(obj.data.vertices)} now", icon='ERROR')
        else:
            self.layout.label(text=f"Bound: {tets} tets ({_KIND_LABELS[kind]})", icon='LINKED')


class VIEW3D_PT_tetdeform_bind(_Sidebar, Panel):
    bl_label = "Bind"
    bl_parent_id = "VIEW3D_PT_tetdeform"

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        settings = context.active_object.tetdeform
        layout.prop(settings, "bind_mode")
        if settings.bind_mode == 'VOXEL_CAGE':
            layout.prop(settings, "cage_resolution")
        else:
            if settings.bind_mode == 'CAGE_OBJECT':
                layout.prop(settings, "cage_object")
            layout.prop(settings, "quality")
            layout.prop(settings, "max_volume")
        row = layout.row(align=True)
        row.operator("object.tetdeform_bind", icon='MOD_MESHDEFORM')
        row.operator("object.tetdeform_unbind", text="", icon='X')


class VIEW3D_PT_tetdeform_handles(_Sidebar, Panel):
    bl_label = "Anchors & Handles"
    bl_parent_id = "VIEW3D_PT_tetdeform"

    def draw(self, context):
        layout = self.layout
        obj = context.active_object
        settings = obj.tetdeform
        layout.prop_search(settings, "anchor_group", obj, "vertex_groups", icon='PINNED')
        row = layout.row()
        row.template_list("OBJECT_UL_tetdeform_handles", "", settings, "handles", settings,
                          "active_handle", rows=3)
        column = row.column(align=True)
        column.operator("object.tetdeform_handle_add", text="", icon='ADD')
        column.operator("object.tetdeform_handle_remove", text="", icon='REMOVE')
        if 0 <= settings.active_handle < len(settings.handles):
            handle = settings.handles[settings.active_handle]
            column = layout.column(align=True)
            column.prop_search(handle, "vertex_group", obj, "vertex_groups")
            column.prop(handle, "control")
        if obj.data.shape_keys is not None:
            layout.prop_search(settings, "handle_shape_key", obj.data.shape_keys, "key_blocks",
                               icon='SHAPEKEY_DATA')
        else:
            layout.label(text="Shape key handles: add shape keys first", icon='SHAPEKEY_DATA')


class VIEW3D_PT_tetdeform_solve(_Sidebar, Panel):
    bl_label = "Solve"
    bl_parent_id = "VIEW3D_PT_tetdeform"

    def draw(self, context):
        layout = self.layout
        settings = context.active_object.tetdeform
        layout.row().prop(settings, "metric", expand=True)
        layout.prop(settings, "result_shape_key")
        layout.prop(settings, "use_heat_map")
        layout.operator("object.tetdeform_solve", icon='PLAY')


class VIEW3D_PT_tetdeform_advanced(_Sidebar, Panel):
    bl_label = "Advanced"
    bl_parent_id = "VIEW3D_PT_tetdeform_solve"
    bl_options = {'DEFAULT_CLOSED'}

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        settings = context.active_object.tetdeform
        for name in ("solver_mode", "max_iterations", "gradient_tolerance", "time_limit"):
            layout.prop(settings, name)


class VIEW3D_PT_tetdeform_stats(_Sidebar, Panel):
    bl_label = "Last Solve"
    bl_parent_id = "VIEW3D_PT_tetdeform"

    @classmethod
    def poll(cls, context):
        return super().poll(context) and context.active_object.tetdeform.has_stats

    def draw(self, context):
        s = context.active_object.tetdeform
        rows = (("Status", s.stat_status), ("Iterations", str(s.stat_iterations)),
                ("Time", f"{s.stat_seconds:.3f} s"), ("Volume ratio", f"{s.stat_volume_ratio:.5f}"),
                ("Stretch", f"{s.stat_stretch:.5f}"), ("Min det J", f"{s.stat_min_det:.4g}"),
                ("Inverted tets", str(s.stat_inverted)),
                ("Handle error", f"{s.stat_handle_error:.3g}"))
        grid = self.layout.grid_flow(row_major=True, columns=2, even_columns=True, align=True)
        for label, value in rows:
            grid.label(text=label)
            grid.label(text=value)


_classes = (OBJECT_UL_tetdeform_handles, VIEW3D_PT_tetdeform, VIEW3D_PT_tetdeform_bind,
            VIEW3D_PT_tetdeform_handles, VIEW3D_PT_tetdeform_solve, VIEW3D_PT_tetdeform_advanced,
            VIEW3D_PT_tetdeform_stats)


def register():
    for cls in _classes:
        bpy.utils.register_class(cls)


def unregister():
    for cls in reversed(_classes):
        bpy.utils.unregister_class(cls)
