# SPDX-License-Identifier: GPL-3.0-or-later
"""Bake Handles: the animator keys the handle controls; Bake solves every frame of a range,
each warm-started from the frame before, and writes the frames as shape keys keyed one per
frame, or as a PC2 point cache played by a Mesh Cache modifier. Settings: Object.tetdeform_bake.
"""
import time

import bpy
import numpy as np
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty, StringProperty
from bpy.types import Operator, Panel, PropertyGroup

from . import animation_io, common, gathering, helpers, panels, results
from .common import UserError

DEFAULT_PREFIX = "TetDeform Bake"
# Output AUTO writes a point cache past these: each shape key holds the whole mesh (12 bytes a
# vertex, in memory and in the .blend), and hundreds of keys make the shape key list unusable.
AUTO_MAX_FRAMES = 250
AUTO_MAX_POINTS = 5_000_000  # frames x vertices, 60 MB of keys


class FrameRangeOutput:
    """The settings Bake Handles and Bake Morph share (a mixin of their PropertyGroups): the
    range, the output, and the figures of the last bake."""
    use_scene_range: BoolProperty(name="Scene Range", default=True,
                                  description="Bake the scene's frame range")
    frame_start: IntProperty(name="Start", default=1, description="First frame to bake")
    frame_end: IntProperty(name="End", default=250, description="Last frame to bake")
    output: EnumProperty(
        name="Output", default='AUTO',
        items=(('AUTO', "Auto", "Shape keys for short ranges and light meshes, a point cache "
                "past 250 frames or 5 million frame vertices"),
               ('KEYS', "Shape Keys", "One shape key per frame, keyed so that one is on at each "
                "frame; they add to the object's other shape keys"),
               ('POINT_CACHE', "Point Cache", "A .pc2 file played by a Mesh Cache modifier: "
                "light .blend files for long ranges and dense meshes")))
    cache_file: StringProperty(
        name="Cache File", default="", subtype='FILE_PATH',
        description="The .pc2 file to write (empty: one named after the object, next to the "
                    ".blend)")
    # --- the last bake, shown in the panel ---
    has_stats: BoolProperty(default=False)
    stat_frames: IntProperty(name="Frames")
    stat_output: StringProperty(name="Output")
    stat_seconds: FloatProperty(name="Time")
    stat_read_seconds: FloatProperty(name="Read Time")
    stat_solve_seconds: FloatProperty(name="Solve Time")
    stat_write_seconds: FloatProperty(name="Write Time")
    stat_iterations: IntProperty(name="Iterations")
    stat_min_det: FloatProperty(name="Min det J", precision=5)
    stat_inverted: IntProperty(name="Inverted Tets")


class TetDeformBakeSettings(FrameRangeOutput, PropertyGroup):
    key_prefix: StringProperty(
        name="Key Prefix", default=DEFAULT_PREFIX,
        description="Names of the frame keys ('<prefix> 0001') and of the Mesh Cache modifier; "
                    "baking again replaces them")


def frame_range(context, settings):
    if settings.use_scene_range:
        return context.scene.frame_start, context.scene.frame_end
    return settings.frame_start, settings.frame_end


def cache_path(obj, settings, stem=None):
    """(path as stored in the modifier, absolute path) of the point cache; by default
    '//<stem>.pc2' (stem: the object's name)."""
    path = settings.cache_file or f"//{bpy.path.clean_name(stem or obj.name)}.pc2"
    if path.startswith("//") and not bpy.data.filepath:
        raise UserError("The point cache goes next to the .blend file: save the file "
                        "first, or set an absolute Cache File")
    return path, bpy.path.abspath(path)


def resolve_output(settings, frames, vertices):
    if settings.output != 'AUTO':
        return settings.output
    big = frames > AUTO_MAX_FRAMES or frames * vertices > AUTO_MAX_POINTS
    return 'POINT_CACHE' if big else 'KEYS'


def remove_bake(obj, prefix):
    """Removes what a bake with this prefix wrote: its frame keys (and their F-curves, those of
    keys deleted by hand too) and its Mesh Cache modifier. The object's other keys, modifiers
    and the mesh stay."""
    animation_io.remove_owned(obj, prefix)
    animation_io.remove_modifier(obj, prefix, 'MESH_CACHE')


def _pause_bake(obj, prefix):
    """Switches off the previous bake while baking anew: its Mesh Cache modifier, its keys, and
    the shape keys' action (with hundreds of dense keys, every frame change re-evaluated it and
    copied the whole Key datablock). Returns what _resume_bake switches back on."""
    paused = []
    modifier = obj.modifiers.get(prefix)
    if modifier is not None and modifier.type == 'MESH_CACHE' and modifier.show_viewport:
        modifier.show_viewport = False
        paused.append(("modifier", prefix))
    keys = obj.data.shape_keys
    for name in animation_io.owned_keys(obj, prefix):
        if not keys.key_blocks[name].mute:
            keys.key_blocks[name].mute = True
            paused.append(("key", name))
    if keys is not None and keys.animation_data is not None and keys.animation_data.action:
        animation = keys.animation_data
        slot = animation.action_slot if animation_io.SLOTTED_ACTIONS else None
        paused.append(("action", (animation.action, slot)))
        animation.action = None
    return paused


def _resume_bake(obj, paused):
    keys = obj.data.shape_keys
    for kind, what in paused:
        if kind == "modifier" and what in obj.modifiers:
            obj.modifiers[what].show_viewport = True
        elif kind == "key" and keys is not None and what in keys.key_blocks:
            keys.key_blocks[what].mute = False
        elif kind == "action" and keys is not None and keys.animation_data is not None:
            action, slot = what
            keys.animation_data.action = action
            if slot is not None:
                keys.animation_data.action_slot = slot


def _unreached(frame, result):
    """Why frame's result is refused, in words."""
    stats, options = result.stats, result.problem.options
    short = f"the handles stopped {stats['handle_error']:.3g} short"
    if stats["status"] == "iteration_limit":
        return (f"Frame {frame} was not reached within Max Iterations ({options.max_iterations}): "
                f"{short}. Raise Max Iterations under Advanced, or key the controls closer to "
                "the frame before")
    if stats["status"] == "time_limit":
        return (f"Frame {frame} was not reached within the Time Limit "
                f"({options.time_limit_seconds:g} s): {short}. Raise the Time Limit under "
                "Advanced (0: no limit)")
    return (f"Frame {frame} cannot be reached without inverting a tet ({stats['message'] or short}"
            f"). Key the controls closer to the frame before, anchor fewer vertices or bind with "
            "more tets")


def _result_key(obj):
    keys = obj.data.shape_keys
    return keys.key_blocks.get(obj.tetdeform.result_shape_key) if keys is not None else None


class FrameBake:
    """What Bake Handles and Bake Morph share, whatever solves their frames: the range and
    output of their settings (Object.<settings_attribute>, a FrameRangeOutput), the frames'
    object-space points (self.points, one (#V, 3) array per frame from the first on) with the
    solves' figures, and finish(): writing them as keyed shape keys or a point cache in place of
    the previous bake of the same prefix, and the figures. A subclass solves (next_job, accept,
    progress of animation_io.ModalJobs) and may act after the writing (_after_write,
    _reports)."""

    settings_attribute = None

    def __init__(self, context, obj, prefix, cache_stem=None):
        settings = getattr(obj, self.settings_attribute)
        first, last = frame_range(context, settings)
        if last < first:
            raise UserError(f"The frame range {first}..{last} is empty: the end must "
                            "not come before the start")
        self.context, self.scene, self.object_name = context, context.scene, obj.name
        self.frames = list(range(first, last + 1))
        self.total = len(self.frames)
        self.output = resolve_output(settings, self.total, len(obj.data.vertices))
        self.path = cache_path(obj, settings, cache_stem) if self.output == 'POINT_CACHE' else None
        self.prefix = prefix
        animation_io.check_own_action(obj, prefix, self._key_names(self.frames)
                                      if self.output == 'KEYS' else ())
        self.points, self.stopped = [], None
        self.iterations, self.min_det, self.inverted = 0, np.inf, 0
        self.solve_seconds = self.read_seconds = 0.0
        self.started = time.perf_counter()
        self.other_seconds = 0.0  # spent on other objects of the same bake (ObjectRuns)

    def object(self):
        obj = bpy.data.objects.get(self.object_name)
        if obj is None:
            raise UserError(f"'{self.object_name}' was deleted during the bake")
        return obj

    @classmethod
    def prepare(cls, context, runs):
        """Has every run read its frames (read(frame)) in one pass over the frames."""
        read_frames(context.scene, runs)

    def add_figures(self, iterations, seconds, min_det, inverted):
        self.iterations += iterations
        self.solve_seconds += seconds
        self.min_det = min(self.min_det, min_det)
        self.inverted += inverted

    def status(self):
        """What the status bar says while the bake runs."""
        return f"frame {min(int(self.progress()) + 1, self.total)} of {self.total}"

    def _after_write(self, obj):
        pass

    def _reports(self, obj):
        """Reports beyond the summary (level, message)."""
        return []

    def finish(self):
        obj = self.object()
        if not self.points:
            raise UserError(f"{self.stopped}. Nothing was baked")
        frames = self.frames[:len(self.points)]
        writing = time.perf_counter()
        if self.output == 'POINT_CACHE':  # first, so that a file that cannot be written
            stored, absolute = self.path   # leaves the previous bake as it was
            try:
                animation_io.write_pc2(absolute, self.points, frames[0])
            except OSError as error:
                raise UserError(f"Cannot write the point cache {absolute}: "
                                f"{error.strerror or error}") from None
        remove_bake(obj, self.prefix)
        if self.output == 'KEYS':
            names = self._key_names(frames)
            animation_io.add_keys(obj, names, self.points)
            animation_io.key_frames(obj, names, frames)
            what = f"{len(names)} shape keys '{names[0]}'..'{names[-1]}'"
        else:
            animation_io.attach_mesh_cache(self.context, obj, self.prefix, stored, frames[0])
            what = f"the point cache {absolute} (Mesh Cache modifier '{self.prefix}')"
        self._after_write(obj)
        end = time.perf_counter()
        seconds = end - self.started - self.other_seconds
        self._store_stats(getattr(obj, self.settings_attribute), len(frames), seconds,
                          end - writing)
        reports = [('INFO', f"Baked frames {frames[0]}..{frames[-1]} in {seconds:.1f} s to "
                            f"{what}; min det J {self.min_det:.3g}, {self.inverted} inverted "
                            "tets")]
        result_key = _result_key(obj)
        if self.output == 'KEYS' and result_key is not None and result_key.value > 0:
            reports.append(('WARNING', f"The Solve result key '{result_key.name}' is on and adds "
                                       "its deformation to the bake: set its value to 0"))
        reports += self._reports(obj)
        if self.stopped is not None:
            reports.append(('ERROR', f"{self.stopped}. The bake stopped there; frames "
                                     f"{frames[0]}..{frames[-1]} were baked and kept"))
        return reports

    def _key_names(self, frames):
        """The names of the frame keys of frames ('<prefix> 0001', ...)."""
        digits = max(4, len(str(frames[-1])))
        return [animation_io.key_name(self.prefix, f, digits) for f in frames]

    def _store_stats(self, settings, frames, seconds, write_seconds):
        settings.has_stats = True
        settings.stat_frames = frames
        settings.stat_output = "shape keys" if self.output == 'KEYS' else "point cache"
        settings.stat_seconds = seconds
        settings.stat_read_seconds = self.read_seconds
        settings.stat_solve_seconds = self.solve_seconds
        settings.stat_write_seconds = write_seconds
        settings.stat_iterations = self.iterations
        settings.stat_min_det = self.min_det
        settings.stat_inverted = self.inverted


class FrameChain:
    """The frames of one object's bake, solved one after the other on the worker thread (the
    `problem` of a results.SolveJob), each warm-started from the frame before; touches no
    bpy data. inputs: the frames' gathering.SolveInputs, read before; first: the first frame's
    problem (built then, so that its errors are found before anything runs). points: the
    solved frames' object-space vertex positions ((#V, 3) float32 each); stopped: why the chain
    ended before its last frame (a sentence), or None."""

    def __init__(self, frames, inputs, first, vertex_count):
        self.frames, self.inputs, self.first = frames, list(inputs), first
        self.vertex_count = vertex_count
        self.points, self.stats, self.stopped = [], [], None

    def solve(self, progress=None, cancel=None):
        previous = None
        for number, frame in enumerate(self.frames[:len(self.inputs)]):
            try:
                problem = self.first if number == 0 else self.inputs[number].problem(previous)
            except UserError as error:
                self.stopped = f"Frame {frame}: {error}"
                break
            self.inputs[number] = None  # its mesh may be the frame's own: let it go
            result = problem.solve(progress=progress, cancel=cancel)
            if not result.ok:
                self.stopped = _unreached(frame, result)
                break
            points = results.key_points(problem, result.points[:self.vertex_count])
            self.points.append(points.astype(np.float32))
            self.stats.append(result.stats)
            previous = result
        return self


def read_frames(scene, runs):
    """Sets each frame of the runs' ranges once, in order, and has every run whose range holds
    it read there (run.read: Bake Handles' inputs, Bake Morph's slider); then the frame the user
    was at again. Frames set in one go without returning to Blender's event loop are evaluated
    but never drawn: drawing the viewport at every frame made the button's bake 9x slower than
    the same bake headless. The runs' previous bakes are switched off meanwhile (see
    _pause_bake). The window is frozen while it reads: each run's read_seconds says how long."""
    started = time.perf_counter()
    original = (scene.frame_current, scene.frame_subframe)
    paused = [(run, _pause_bake(run.object(), run.prefix)) for run in runs]
    try:
        for frame in sorted(set().union(*(run.frames for run in runs))):
            scene.frame_set(frame)
            for run in runs:
                if run.frames[0] <= frame <= run.frames[-1]:
                    run.read(frame)
    finally:
        for run, what in paused:
            _resume_bake(run.object(), what)
        scene.frame_set(original[0], subframe=original[1])
    for run in runs:
        run.read_seconds = time.perf_counter() - started


class BakeRun(FrameBake):
    """One object's bake of the handles: every frame's inputs read first (read_frames, on
    Blender's main thread), then the frames solved as one job (FrameChain), each from the frame
    before (see animation_io.ModalJobs)."""

    settings_attribute = "tetdeform_bake"
    cancel_message = "Bake cancelled: nothing was changed"

    def __init__(self, context, obj):
        prefix = obj.tetdeform_bake.key_prefix.strip()
        if not prefix:
            raise UserError("Give the bake a Key Prefix")
        super().__init__(context, obj, prefix)
        self.original_frame = (self.scene.frame_current, self.scene.frame_subframe)
        self._reads = gathering.CachedReads()
        self._inputs, self._first, self._read_stop = [], None, None
        self._chain = self._job = None

    @staticmethod
    def applies(obj):
        """Whether a selected object is one to bake: bound or given handles."""
        return helpers.is_bound(obj) or len(obj.tetdeform.handles) > 0

    def read(self, frame):
        """Reads the inputs at frame (the scene's current one). An error at the first frame
        refuses the bake; at a later one, the bake stops there."""
        if self._read_stop is not None:
            return
        try:
            inputs = gathering.gather_inputs(self.object(), self._reads)
            if not self._inputs:
                self._first = inputs.problem()
        except UserError as error:
            if not self._inputs:
                raise UserError(str(error), self.object_name) from None
            self._read_stop = f"Frame {frame}: {error}"
            return
        self._inputs.append(inputs)

    def next_job(self):
        if self._chain is not None:
            return None
        if not self._inputs:  # not read along with other runs (prepare)
            self.prepare(self.context, [self])
        self._chain = FrameChain(self.frames, self._inputs, self._first,
                                 len(self.object().data.vertices))
        self._inputs = []
        self._job = results.SolveJob(self._chain)
        self._job.start()
        return self._job

    def progress(self):
        if self._chain is None:
            return 0
        done = len(self._chain.points)
        if self._job.done or done == self.total:
            return done
        return done + min(self._job.iteration / self._first.options.max_iterations, 0.99)

    def accept(self, chain):
        self.points = chain.points
        self.stopped = chain.stopped or self._read_stop
        for stats in chain.stats:
            self.add_figures(stats["iterations"], stats["seconds"], stats["min_det"],
                             stats["inverted"])

    def abort(self):
        pass  # read_frames put the frame and the previous bake back; nothing else was changed

    def _after_write(self, obj):
        frame, subframe = self.original_frame
        self.scene.frame_set(frame, subframe=subframe)  # evaluates the new bake at that frame


class OBJECT_OT_tetdeform_bake(animation_io.ModalJobs, common.MeshOperator, Operator):
    """Solve every frame of the range (each from the frame before) and write the frames as
    keyed shape keys or a point cache; baking again replaces them. Esc cancels"""
    bl_idname = "object.tetdeform_bake"
    bl_label = "Bake Handles"
    bl_options = {'REGISTER', 'UNDO'}

    run_class = BakeRun
    several_objects = True
    writes_object = False


class OBJECT_OT_tetdeform_bake_clear(common.MeshOperator, Operator):
    """Remove the baked frame keys and the bake's Mesh Cache modifier (the .pc2 file stays)"""
    bl_idname = "object.tetdeform_bake_clear"
    bl_label = "Clear Bake"
    bl_options = {'REGISTER', 'UNDO'}
    writes_object = False

    def execute(self, context):
        obj = context.active_object
        prefix = obj.tetdeform_bake.key_prefix.strip()
        try:
            animation_io.check_own_action(obj, prefix)
        except UserError as error:
            self.report({'ERROR'}, str(error))
            return {'CANCELLED'}
        remove_bake(obj, prefix)
        obj.tetdeform_bake.has_stats = False
        return {'FINISHED'}


class VIEW3D_PT_tetdeform_bake(panels.Sidebar, Panel):
    bl_label = "Bake Handles"
    bl_parent_id = "VIEW3D_PT_tetdeform"
    bl_options = {'DEFAULT_CLOSED'}

    def draw(self, context):
        draw_panel(self.layout, context, context.active_object.tetdeform_bake, ("key_prefix",),
                   "object.tetdeform_bake", "object.tetdeform_bake_clear")


def draw_panel(layout, context, settings, more, operator, clear_operator):
    """The panel of a bake (a FrameRangeOutput's settings, the properties `more`, the bake and
    clear buttons, the last bake's figures): Bake Handles' and Bake Morph's."""
    layout.use_property_split = True
    layout.use_property_decorate = False
    layout.prop(settings, "use_scene_range")
    if settings.use_scene_range:
        layout.label(text=f"Frames {context.scene.frame_start}..{context.scene.frame_end}")
    else:
        column = layout.column(align=True)
        column.prop(settings, "frame_start")
        column.prop(settings, "frame_end")
    layout.prop(settings, "output")
    if settings.output != 'KEYS':
        layout.prop(settings, "cache_file")
    for name in more:
        layout.prop(settings, name)
    running = animation_io.running_status(context.active_object, operator)
    if running is not None:
        panels.message(layout, f"Baking {running}", 'TIME')
    row = layout.row(align=True)
    row.enabled = running is None
    row.operator(operator, icon='REC')
    row.operator(clear_operator, text="", icon='X')
    if settings.has_stats:
        animation_io.draw_figures(layout, (
            ("Baked", f"{settings.stat_frames} frames, {settings.stat_output}"),
            ("Time", f"{settings.stat_seconds:.2f} s"),
            *([("Reading frames", f"{settings.stat_read_seconds:.2f} s")]
              if settings.stat_read_seconds > 0 else []),
            ("Solving", f"{settings.stat_solve_seconds:.2f} s"),
            ("Writing", f"{settings.stat_write_seconds:.2f} s"),
            ("Iterations", str(settings.stat_iterations)),
            ("Min det J", f"{settings.stat_min_det:.4g}"),
            ("Inverted tets", str(settings.stat_inverted))))


_classes = (TetDeformBakeSettings, OBJECT_OT_tetdeform_bake, OBJECT_OT_tetdeform_bake_clear,
            VIEW3D_PT_tetdeform_bake)

register, unregister = animation_io.registration(_classes, "tetdeform_bake", TetDeformBakeSettings)
