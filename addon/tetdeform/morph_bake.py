# SPDX-License-Identifier: GPL-3.0-or-later
"""Bake Morph: the morph solved exactly at the slider's value on every frame of a range, where
the driven in-betweens only crossfade between solved samples (which shrinks whatever turns).
The slider's value is read at each frame as the animation system gives it (its action, NLA
strips, drivers: bake.read_frames sets the frames), the morph (morph.MorphRun's
shapes, bind and anchors) is solved at those values in one sequence, each from the one before,
and the frames are written as Bake Handles writes them (bake.FrameBake): shape keys keyed one
per frame, or a PC2 point cache played by a Mesh Cache modifier, named '<morph name> Bake'.
While baked, the morph's in-between keys are muted so that they do not add on top; Clear Morph
Bake removes the bake and unmutes them, and Clear Morph (here, as it builds on the morph)
removes the morph with its bake. Settings: Object.tetdeform_morph_bake."""
import numpy as np
from bpy.props import BoolProperty
from bpy.types import Operator, Panel, PropertyGroup

from . import animation_io, bake, common, morph, panels
from .common import UserError


class TetDeformMorphBakeSettings(bake.FrameRangeOutput, PropertyGroup):
    """Bake Morph's range and output, and its last figures."""


def bake_prefix(name):
    """The name of a morph's baked frame keys and Mesh Cache modifier: not '<name> <number>',
    so the morph's own in-betweens and the bake never take each other's keys."""
    return f"{name} Bake"


def samples_for(values, step):
    """The sorted samples solved for the frames' values s (in [0, K-1]): every distinct value,
    and from 0 on enough samples between them that no step is longer than `step`. The Morph
    steps by its in-betweens' spacing, and so does the bake whatever the slider does (a jump, a
    range starting at 0.9): each sample starts from the one before, and small steps follow the
    branch the Morph followed instead of another minimum of a large turn."""
    samples = [0.0]
    for value in np.unique(values):
        gap = value - samples[-1]
        if gap <= 0:
            continue
        count = int(np.ceil(gap / step - 1e-9))
        samples += [samples[-1] + gap * k / count for k in range(1, count)] + [float(value)]
    return samples


def _set_inbetweens_muted(obj, name, mute):
    keys = obj.data.shape_keys
    for key_name in animation_io.owned_keys(obj, name):
        keys.key_blocks[key_name].mute = mute


class MorphBakeRun(bake.FrameBake):
    """The morph solved at the slider's value of each frame, as one job (animation_io.ModalJobs)."""

    settings_attribute = "tetdeform_morph_bake"
    cancel_message = "Bake Morph cancelled: nothing was changed"

    def __init__(self, context, obj):
        self.name = obj.tetdeform_morph.name.strip()
        if self.name and (not animation_io.owned_keys(obj, self.name)
                          or self.name not in obj.keys()):
            raise UserError(f"'{obj.name}' has no morph '{self.name}' yet (its "
                            "in-between keys and slider): press Morph first, then key "
                            "the slider and bake it")
        self.morph = morph.MorphRun(context, obj)  # the shapes, bind and anchors, checked
        prefix = bake_prefix(self.name)
        super().__init__(context, obj, prefix, cache_stem=f"{obj.name} {prefix}")
        self.step = 1.0 / (obj.tetdeform_morph.inbetweens + 1)
        self.values, self.rows = [], None

    def read(self, frame):
        """Reads the slider's value at frame (the scene's current one) as the animation system
        gives it: its action, NLA strips and drivers alike."""
        self.values.append(animation_io.evaluated_property(self.context, self.object(),
                                                           self.name))

    def _plan(self):
        """The samples of the frames' values, once they are read."""
        # The drivers clamp the slider to 0..1 as well; 1 is the chain's last shape.
        self.values = np.clip(self.values, 0.0, 1.0)
        s = self.values * (len(self.morph.labels) - 1)
        samples = samples_for(s, self.step)
        self.rows = np.searchsorted(samples, s)  # exact: the samples hold the values themselves
        self.morph.problem.samples = samples
        self.morph.problem.crossfade_tolerance = 0.0  # the frames' own values, exactly

    @staticmethod
    def applies(obj):
        """Whether a selected object is one to bake: it has a morph (its slider)."""
        return obj.tetdeform_morph.name.strip() in obj.keys()

    def next_job(self):
        if self.rows is None:
            if not len(self.values):  # not read along with other runs (prepare)
                self.prepare(self.context, [self])
            self._plan()
        return self.morph.next_job()

    def progress(self):
        """Frames whose value is solved (the samples are solved in order)."""
        if self.rows is None:
            return 0
        return int(np.count_nonzero(self.rows < self.morph.progress()))

    def accept(self, outcome):
        self.morph.accept(outcome)  # refuses an unreached sample or an inverted tet
        frame = self.morph.frame
        points = {row: frame.object_points(outcome.points(row)).astype(np.float32)
                  for row in np.unique(self.rows)}
        self.points = [points[row] for row in self.rows]
        self.add_figures(sum(s.get("iterations", 0) for s in outcome.sequence.stats),
                         outcome.seconds, min(q["min_det"] for q in outcome.quality),
                         sum(q["inverted"] for q in outcome.quality))

    def abort(self):
        pass  # nothing is changed before finish()

    def _after_write(self, obj):
        _set_inbetweens_muted(obj, self.name, True)
        obj.data.update()

    def _reports(self, obj):
        distinct = len(np.unique(self.rows))
        reports = [('INFO', f"The morph '{self.name}' solved at {distinct} slider values "
                            f"({len(self.morph.problem.samples)} samples); its in-between keys "
                            "are muted while the bake plays (Clear Morph Bake turns them on)")]
        if np.ptp(self.values) == 0:
            reports.append(('WARNING', f"The slider '{self.name}' does not change over the "
                                       f"range: every frame shows it at {self.values[0]:.3g}. "
                                       "Key it (or drive it, or play it in the NLA), then bake "
                                       "again"))
        return reports


class OBJECT_OT_tetdeform_morph_bake(animation_io.ModalJobs, common.MeshOperator, Operator):
    """Solve the morph exactly at the slider's value on every frame of the range and write the
    frames as keyed shape keys or a point cache (the in-betweens are muted meanwhile); baking
    again replaces them. Esc cancels"""
    bl_idname = "object.tetdeform_morph_bake"
    bl_label = "Bake Morph"
    bl_options = {'REGISTER', 'UNDO'}

    run_class = MorphBakeRun
    several_objects = True


class OBJECT_OT_tetdeform_morph_clear(common.MeshOperator, Operator):
    """Remove the morph: its in-between keys and their drivers (with those left of in-betweens
    deleted by hand) and its bake. The slider and its keyframes stay unless Remove Slider, so
    that morphing again plays the same animation"""
    bl_idname = "object.tetdeform_morph_clear"
    bl_label = "Clear Morph"
    bl_options = {'REGISTER', 'UNDO'}

    remove_slider: BoolProperty(
        name="Remove Slider", default=False,
        description="Also remove the slider (the object's custom property) and its keyframes")
    remove_bake: BoolProperty(
        name="Remove Bake", default=True,
        description="Also remove the Bake Morph frames (keys or Mesh Cache modifier; the .pc2 "
                    "file stays), which would go on playing the morph")

    def execute(self, context):
        obj = context.active_object
        try:
            name = morph.morph_name(obj)
            animation_io.check_own_action(obj, name)
            if self.remove_bake:
                animation_io.check_own_action(obj, bake_prefix(name))
        except UserError as error:
            self.report({'ERROR'}, str(error))
            return {'CANCELLED'}
        baked = self.remove_bake and is_baked(obj, name)
        if baked:
            clear_bake(obj, name)
        keys, orphans = morph.remove_morph(obj, name)
        slider = self.remove_slider and animation_io.remove_property(obj, name)
        if not (keys or orphans or baked or slider):
            self.report({'INFO'}, f"'{obj.name}' has no morph '{name}': nothing to clear")
            return {'CANCELLED'}
        obj.tetdeform_morph.has_stats = False
        obj.data.update()
        removed = [f"{keys} in-between keys with their drivers"] if keys else []
        if orphans:
            removed.append(f"{orphans} drivers of in-betweens deleted by hand")
        if baked:
            removed.append("its bake")
        if slider:
            removed.append("the slider and its keyframes")
        self.report({'INFO'}, f"Cleared the morph '{name}' on '{obj.name}': "
                              f"{', '.join(removed)}")
        return {'FINISHED'}


class OBJECT_OT_tetdeform_morph_bake_clear(common.MeshOperator, Operator):
    """Remove the baked morph (its frame keys or Mesh Cache modifier; the .pc2 file stays) and
    turn the morph's driven in-betweens on again"""
    bl_idname = "object.tetdeform_morph_bake_clear"
    bl_label = "Clear Morph Bake"
    bl_options = {'REGISTER', 'UNDO'}

    def execute(self, context):
        obj = context.active_object
        name = obj.tetdeform_morph.name.strip()
        try:
            animation_io.check_own_action(obj, bake_prefix(name))
        except UserError as error:
            self.report({'ERROR'}, str(error))
            return {'CANCELLED'}
        clear_bake(obj, name)
        return {'FINISHED'}


def clear_bake(obj, name):
    """Removes the bake of the morph `name` (Clear Morph Bake; Clear Morph too) and turns its
    in-betweens on again."""
    bake.remove_bake(obj, bake_prefix(name))
    _set_inbetweens_muted(obj, name, False)
    obj.data.update()
    obj.tetdeform_morph_bake.has_stats = False


def is_baked(obj, name):
    prefix = bake_prefix(name)
    modifier = obj.modifiers.get(prefix)
    return bool(animation_io.owned_keys(obj, prefix)) or (modifier is not None
                                                           and modifier.type == 'MESH_CACHE')


class VIEW3D_PT_tetdeform_morph_bake(panels.Sidebar, Panel):
    bl_label = "Bake Morph"
    bl_parent_id = "VIEW3D_PT_tetdeform_morph"

    def draw(self, context):
        layout = self.layout
        obj = context.active_object
        name = obj.tetdeform_morph.name.strip()
        keys = obj.data.shape_keys
        if is_baked(obj, name) and any(not keys.key_blocks[key].mute
                                       for key in animation_io.owned_keys(obj, name)):
            layout.label(text="In-betweens on again (Morph ran): bake again or clear",
                         icon='ERROR')
        bake.draw_panel(layout, context, obj.tetdeform_morph_bake, (),
                        "object.tetdeform_morph_bake", "object.tetdeform_morph_bake_clear")


_classes = (TetDeformMorphBakeSettings, OBJECT_OT_tetdeform_morph_bake,
            OBJECT_OT_tetdeform_morph_clear, OBJECT_OT_tetdeform_morph_bake_clear,
            VIEW3D_PT_tetdeform_morph_bake)

register, unregister = animation_io.registration(_classes, "tetdeform_morph_bake",
                                                 TetDeformMorphBakeSettings)
