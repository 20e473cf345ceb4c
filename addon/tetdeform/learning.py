# SPDX-License-Identifier: GPL-3.0-or-later
"""Deformation learning (the paper's Sec. 5.4, Eqs. 8-9) in the add-on: shape keys of the bound
object are example poses, and Solve then follows their style, solving for the blend weights
with the positions. The keys' tet states come from the compatible-target step the morph and the
transfer share (shapes.tet_state). Settings: Object.tetdeform_learning."""

import bpy
import numpy as np
from bpy.props import BoolProperty, CollectionProperty, StringProperty
from bpy.types import Operator, Panel, PropertyGroup

from . import animation_io, helpers, operators, shapes, ui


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


def example_object(obj):
    """The object whose shape keys are the examples: the Source, or obj itself."""
    return obj.tetdeform_learning.source or obj


def candidate_keys(obj):
    """Shape keys that may be examples: all of the example object's but its reference key and
    obj's result key."""
    keys = example_object(obj).data.shape_keys
    if keys is None:
        return []
    skip = {keys.reference_key.name}
    if example_object(obj) == obj:
        skip.add(obj.tetdeform.result_shape_key)
    return [k for k in keys.key_blocks if k.name not in skip]


# Tet states of example keys, by (object, key, digests of the key's positions and the bind):
# untangling a mesh bind's interior (or fitting a cage) per key is the slow part, and a bake or
# a sequence of solves asks for the same keys again.
_STATES = {}


def _tet_state(mesh, embedding, frame, positions, label, metric):
    signature = (hash(positions.tobytes()), hash(mesh.vertices.tobytes()),
                 None if embedding is None else hash(embedding.tet.tobytes()))
    if signature not in _STATES:
        if len(_STATES) > 64:
            _STATES.clear()
        _STATES[signature] = shapes.tet_state(mesh, embedding, frame.points(positions), label,
                                              metric)[0]
    return _STATES[signature]


def examples(obj, mesh, embedding, frame, metric):
    """(tet states, the source's rest state or None, weight labels) of the ticked example keys
    for gather, or (None, None, None) when learning is off; refuses missing keys, none ticked,
    keys that are the rest pose and a source of another topology. A Source's keys and Basis
    become tet states of obj's bind (the same tets: the paper's X != Y case)."""
    settings = obj.tetdeform_learning
    if not settings.use:
        return None, None, None
    source = example_object(obj)
    if source != obj:
        shapes.check_same_topology(obj, source, "a learning Source must have the vertices and "
                                                "faces of the object")
    names = [e.name for e in settings.examples]
    if not names:
        raise operators.UserError("Learn from Examples is on but no example key is ticked: tick "
                                  "the shape keys to learn from, or turn learning off")
    blocks = source.data.shape_keys.key_blocks if source.data.shape_keys else {}
    states = []
    for name in names:
        if name not in blocks:
            raise operators.UserError(f"The example key '{name}' no longer exists in "
                                      f"'{source.name}': untick it in Learn from Examples")
        key = blocks[name]
        moved = helpers.shape_key_positions(key) - helpers.shape_key_positions(key.relative_key)
        size = float(np.ptp(helpers.shape_key_positions(key.relative_key), axis=0).max()) or 1.0
        if key == key.relative_key or np.abs(moved).max() <= 1e-9 * size:
            raise operators.UserError(f"The example key '{name}' is the same as Basis: it "
                                      "teaches nothing. Shape it into an example pose, or "
                                      "untick it")
        states.append(_tet_state(mesh, embedding, frame, helpers.shape_key_positions(key),
                                 f"the example key '{name}'", metric))
    rest = None
    if source != obj:
        basis = helpers.shape_key_positions(source.data.shape_keys.reference_key)
        rest = _tet_state(mesh, embedding, frame, basis, f"the Basis of '{source.name}'", metric)
    labels = (["Rest"] if settings.include_rest else []) + names
    return states, rest, labels


def store_weights(obj, result):
    """Keeps the solved weights of a learning solve for Last Solve ('' otherwise)."""
    labels = getattr(result.problem, "example_labels", None)
    obj.tetdeform_learning.stat_weights = "" if result.weights is None else ", ".join(
        f"{label} {w:.3f}" for label, w in zip(labels, result.weights))


class OBJECT_OT_tetdeform_example_toggle(operators._MeshOperator, Operator):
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
        elif self.key in {k.name for k in candidate_keys(obj)}:
            examples.add().name = self.key
        else:
            self.report({'ERROR'}, f"'{self.key}' is not a shape key that can be an example "
                                   "(Basis and the result key cannot)")
            return {'CANCELLED'}
        return {'FINISHED'}


class VIEW3D_PT_tetdeform_learning(ui._Sidebar, Panel):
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
        ui._labelled(layout, "Source", settings, "source")
        keys = candidate_keys(obj)
        if not keys:
            ui._message(layout, "Add shape keys with example poses", 'INFO')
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
