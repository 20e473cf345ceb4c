# SPDX-License-Identifier: GPL-3.0-or-later
"""Deformation learning (the paper's Sec. 5.4, Eqs. 8-9) in the add-on: shape keys of the bound
object are example poses, and Solve then follows their style, solving for the blend weights
with the positions. The examples a solve gathers, as tet states (shapes.tet_state), are
example_poses.py: this module has the settings, the key toggle and the panel. Settings:
Object.tetdeform_learning."""

import bpy
from bpy.props import BoolProperty, CollectionProperty, StringProperty
from bpy.types import Operator, Panel, PropertyGroup

from . import animation_io, common, example_poses, panels


class TetDeformExampleKey(PropertyGroup):
    name: StringProperty(name="Shape Key")


class TetDeformLearningSettings(PropertyGroup):
    use: BoolProperty(
        name="Learn from Examples", default=False,
        description="Solve follows the style of the ticked shape keys (example poses), with "
                    "their blend weights solved for (the paper's deformation learning)")
    source: bpy.props.PointerProperty(
        name="Source", type=bpy.types.Object,
        poll=lambda self, ob: (ob.type == 'MESH'
                              and ob.tetdeform_learning.as_pointer() != self.as_pointer()),
        description="Learn from the shape keys of another mesh with the same topology (its "
                    "Basis is its rest pose); empty: the object's own shape keys")
    include_rest: BoolProperty(
        name="Rest Pose as Example", default=True,
        description="The rest pose is an example too, so that small edits stay plain "
                    "deformations")
    examples: CollectionProperty(type=TetDeformExampleKey)
    stat_weights: StringProperty(name="Weights")


class OBJECT_OT_tetdeform_example_toggle(common.MeshOperator, Operator):
    """Use this shape key as an example pose of Learn from Examples, or stop using it"""
    bl_idname = "object.tetdeform_example_toggle"
    bl_label = "Toggle Example"
    bl_options = {'REGISTER', 'UNDO'}

    key: StringProperty(name="Shape Key")

    def execute(self, context):
        obj = context.active_object
        examples = obj.tetdeform_learning.examples
        index = examples.find(self.key)
        if index >= 0:
            examples.remove(index)
        elif self.key in {k.name for k in example_poses.candidate_keys(obj)}:
            examples.add().name = self.key
        else:
            self.report({'ERROR'}, f"'{self.key}' is not a shape key that can be an example "
                                   "(Basis and the result key cannot)")
            return {'CANCELLED'}
        return {'FINISHED'}


class VIEW3D_PT_tetdeform_learning(panels.Sidebar, Panel):
    bl_label = "Learn from Examples"
    bl_parent_id = "VIEW3D_PT_tetdeform_solve"
    bl_options = {'DEFAULT_CLOSED'}

    def draw_header(self, context):
        self.layout.prop(context.active_object.tetdeform_learning, "use", text="")

    def draw(self, context):
        obj = context.active_object
        settings = obj.tetdeform_learning
        layout = self.layout
        layout.active = settings.use
        panels.labelled(layout, "Source", settings, "source")
        keys = example_poses.candidate_keys(obj)
        if not keys:
            panels.message(layout, "Add shape keys with example poses", 'INFO')
            return
        ticked = {e.name for e in settings.examples}
        column = layout.column(align=True)
        for key in keys:
            on = key.name in ticked
            column.operator(OBJECT_OT_tetdeform_example_toggle.bl_idname, text=key.name,
                            icon='CHECKBOX_HLT' if on else 'CHECKBOX_DEHLT',
                            depress=on).key = key.name
        layout.prop(settings, "include_rest")


_classes = (TetDeformExampleKey, TetDeformLearningSettings, OBJECT_OT_tetdeform_example_toggle,
            VIEW3D_PT_tetdeform_learning)

register, unregister = animation_io.registration(_classes, "tetdeform_learning",
                                                 TetDeformLearningSettings)
