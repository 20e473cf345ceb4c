# SPDX-License-Identifier: GPL-3.0-or-later
"""Live editing: while Live runs, the result shape key follows the handles' controls as they
move (G/R/S, the gizmo, the N-panel fields, playback of keyed Empties). Each update warm-starts
the bound solver (api.Session) and works within a time budget, the embedding apply and the key
write included; when the hand rests it iterates on in idle time until the shape settles on what
Solve gives, and then writes the figures and the distortion colours. LiveSession is that update
path, shared by the modal operator and the benchmark (scripts/bench_live.py). Settings:
Object.tetdeform_live."""
import time

import bpy
import numpy as np
from bpy.props import FloatProperty, IntProperty, StringProperty
from bpy.types import Operator, Panel, PropertyGroup

from . import animation_io, api, common, gathering, helpers, panels, results
from .common import UserError

# Live operators running, by object name: the button and the shortcut toggle them.
_RUNNING = {}
# How often the modal operator looks at the controls (seconds): above 30 Hz.
_TICK = 1.0 / 60.0


class TetDeformLiveSettings(PropertyGroup):
    budget: FloatProperty(
        name="Budget", default=25.0, min=1.0, soft_max=200.0, precision=0, subtype='NONE',
        description="Milliseconds an update may take (solve, embedding and key write); the "
                    "solver returns its best flip-free shape within it and goes on when the hand "
                    "rests")
    stat_updates: IntProperty(name="Updates")
    stat_median_ms: FloatProperty(name="Median Update", precision=1)
    stat_state: StringProperty(name="State")


class LiveSession:
    """The bound problem of a mesh object kept across updates: update(budget) reads the
    controls, gives the solver their new transforms when they moved, iterates within the budget
    and writes the result key. Raises UserError (like Solve) on a problem."""

    def __init__(self, obj, linear=None):
        self.name = obj.name
        self._reads = gathering.CachedReads()
        with_key = obj.tetdeform.handle_shape_key != ""
        self.problem = gathering.gather(obj, reads=self._reads)
        if linear is not None:  # "auto", "cholesky" or "cg": the benchmark compares them
            self.problem.options.linear = linear
        self.session = api.Session(self.problem)
        # The first run builds what the updates then reuse (the Hessian's pattern and reduced
        # product, the coarse grid's factorization): at Live's start, not in the first drag.
        self.session.step(0.0)
        self._targets = list(self.problem.transforms)
        self._key_group = with_key  # the shape-key handle group comes last and never moves
        count = len(obj.data.vertices)
        points = (self.problem.embedding.num_points if self.problem.embedding is not None
                  else self.problem.mesh.num_vertices)
        self._points = np.empty((points, 3))
        self._object = np.empty((count, 3), dtype=np.float32)
        # Solve frame to object space, for row vectors.
        self._to_object = np.linalg.inv(self.problem.solve_frame.linear).T
        self._write_seconds = 0.0
        # The work since the controls last moved: the settled shape's Iterations in Last Solve.
        self._since_move = {"iterations": 0, "seconds": 0.0}
        self.settled = False  # the figures of the settled shape are written
        self.message = ""     # why the settled shape is not the deformation asked for
        self.times = []       # seconds of each update that solved, for the panel and the bench

    def object(self):
        obj = bpy.data.objects.get(self.name)
        if obj is None or not helpers.is_bound(obj):
            raise UserError(f"'{self.name}' was deleted or unbound during Live")
        return obj

    def _current_targets(self, obj):
        frame, rest = self.problem.solve_frame, self._reads.bind(obj)[2]
        if self.problem.skin is not None:
            # Under Armature modifiers the anchors and the shape-key handle move with the pose,
            # and the key written next is the corrective of the current pose.
            self.problem.skin = self._reads.skin(obj)
            transforms = gathering.constraint_groups(obj, frame, rest, self._reads,
                                                     self.problem.skin)[3]
        else:
            transforms = gathering.object_handles(obj, frame, rest, self._reads)[2]
            if self._key_group:
                transforms.append(None)
        if len(transforms) != len(self._targets):
            raise UserError("The handles changed during Live: leave Live and start "
                            "it again")
        return transforms

    def update(self, budget):
        """One update within budget seconds. Returns a dict: moved (the controls moved since the
        last update), iterations, seconds (the whole update; solve_seconds of it the solver's,
        write_seconds the embedding apply and the key write), reached (the shape has reached
        the current targets), done (settled: nothing left to do)."""
        start = time.perf_counter()
        obj = self.object()
        moved = self._follow(obj)
        if self.session.done and not moved:
            if not self.settled:
                self._write_settled(obj)
            return {"moved": False, "iterations": 0, "seconds": time.perf_counter() - start,
                    "solve_seconds": 0.0, "write_seconds": 0.0, "reached": True, "done": True}
        solving = time.perf_counter()
        left = budget - (solving - start) - self._write_seconds
        stats = self.session.step(max(left, 1e-6))
        written = time.perf_counter()
        self._write(obj)
        end = time.perf_counter()
        self._write_seconds = end - written
        self.times.append(end - start)
        self._since_move["iterations"] += stats["iterations"]
        self._since_move["seconds"] += end - start
        return {"moved": moved, "iterations": stats["iterations"], "seconds": end - start,
                "solve_seconds": written - solving, "write_seconds": end - written,
                "reached": stats["reached"], "done": stats["done"]}

    def _follow(self, obj):
        """Gives the solver the controls' transforms that changed since it last saw them;
        returns whether any did."""
        targets = self._current_targets(obj)
        moved = [t is not None and not np.array_equal(t, old)
                 for t, old in zip(targets, self._targets)]
        if any(moved):
            self.session.set_targets([t if m else None for t, m in zip(targets, moved)])
            self._targets = targets
            self.settled = False
            self._since_move = {"iterations": 0, "seconds": 0.0}
        return any(moved)

    def _write(self, obj):
        points = self.session.points(out=self._points)
        if self.problem.skin is not None:
            self._object[...] = results.key_points(self.problem, points[:len(self._object)])
        else:
            np.matmul(points[:len(self._object)], self._to_object, out=self._object,
                      casting='same_kind')
        # Recorded as the add-on's once, by finish(): a checksum per update would take 2 ms of
        # the 25 ms budget on 99k vertices.
        helpers.write_shape_key(obj, obj.tetdeform.result_shape_key, self._object)

    def _write_settled(self, obj):
        """The settled shape as Solve writes it: the key, the heat map and the figures."""
        self.settled = True
        result = self.session.result()
        result.stats.update(self._since_move)
        try:
            results.apply_result(obj, self.problem, result)
            self.message = ""
        except UserError as error:  # e.g. unreachable: the flip-free shape stays
            self.message = str(error)

    def finish(self):
        """Settles at the controls' current transforms (the Time Limit and Max Iterations of
        Solve apply) and writes the figures; returns the message of a result that is not the
        deformation asked for ('' when it is). Esc that cancels a G and Esc that leaves Live may
        come before a tick has seen the control go back."""
        obj = self.object()
        self._follow(obj)
        if not self.session.done:
            self.session.step(0.0)
            self._write(obj)
        if not self.settled:
            self._write_settled(obj)
        results.record_result_key(obj)  # what the updates wrote, also when refused
        return self.message

    def median_ms(self):
        return 1e3 * float(np.median(self.times)) if self.times else 0.0


def _redraw(context):
    """Redraws the 3D views: the sidebar's Live button and figures change without an event."""
    for area in context.screen.areas:
        if area.type == 'VIEW_3D':
            area.tag_redraw()


class OBJECT_OT_tetdeform_live(common.MeshOperator, Operator):
    """Live editing: the result key follows the handles' controls while you move them (G, R, S,
    the gizmo, playback). Esc, or Live again, leaves it; the result stays as one undo step"""
    bl_idname = "object.tetdeform_live"
    bl_label = "Live"
    bl_options = {'REGISTER', 'UNDO'}
    writes_object = False

    def execute(self, context):
        self.report({'ERROR'}, "Live needs a window (scripts drive tetdeform.live.LiveSession)")
        return {'CANCELLED'}

    def invoke(self, context, _event):
        if context.window is None:
            return self.execute(context)
        obj = common.mesh_object(context, self.writes_object)
        running = _RUNNING.get(obj.name)
        if running is not None:  # the toggle: the running operator leaves at its next tick
            running.stop_requested = True
            return {'CANCELLED'}
        try:
            with common.object_mode(context):
                context.view_layer.update()
                self._live = LiveSession(obj)
        except (UserError, ValueError, RuntimeError) as error:
            self.report({'ERROR'}, str(error))
            return {'CANCELLED'}
        self.stop_requested = False
        self._shown = None  # (state, updates) last shown
        _RUNNING[obj.name] = self
        wm = context.window_manager
        self._timer = wm.event_timer_add(_TICK, window=context.window)
        wm.modal_handler_add(self)
        self._status(context, "starting")
        return {'RUNNING_MODAL'}

    def resync(self):
        """Writes the settled shape again at the next tick: an undo replaced the key."""
        self._live.settled = False
        self._shown = None

    def _status(self, context, state):
        live = self._live
        context.workspace.status_text_set(
            f"TetDeform Live: {state}, {live.median_ms():.0f} ms per update "
            f"({len(live.times)} updates). Esc to leave")

    def _end(self, context):
        _RUNNING.pop(self._live.name, None)
        context.window_manager.event_timer_remove(self._timer)
        context.workspace.status_text_set(None)
        _redraw(context)

    def _store(self, context, state):
        obj = bpy.data.objects.get(self._live.name)
        if obj is not None:
            settings = obj.tetdeform_live
            settings.stat_updates = len(self._live.times)
            settings.stat_median_ms = self._live.median_ms()
            settings.stat_state = state
        _redraw(context)

    def modal(self, context, event):
        errors = (UserError, ValueError, RuntimeError)
        if self.stop_requested or (event.type == 'ESC' and event.value == 'PRESS'):
            self._end(context)
            try:
                message = self._live.finish()
            except errors as error:
                self.report({'ERROR'}, str(error))
                return {'CANCELLED'}
            self._store(context, "left")
            if message:
                self.report({'WARNING'}, message)
            return {'FINISHED'}
        if event.type == 'TIMER':
            obj = bpy.data.objects.get(self._live.name)
            if obj is not None and obj.mode != 'OBJECT':
                return {'PASS_THROUGH'}  # Edit Mode owns the mesh meanwhile
            try:
                stats = self._live.update(obj.tetdeform_live.budget / 1e3 if obj else 0.025)
            except errors as error:
                self._end(context)
                self.report({'ERROR'}, str(error))
                return {'CANCELLED'}
            if self._live.settled:
                state = "stopped short" if self._live.message else "settled"
            else:
                state = "following" if not stats["reached"] else "settling"
            shown = (state, len(self._live.times))
            if shown != self._shown:  # idle ticks leave the status bar and the panel alone
                self._shown = shown
                self._status(context, state)
                self._store(context, state)
        return {'PASS_THROUGH'}


def is_running(obj):
    return obj is not None and obj.name in _RUNNING


# The states Live stores while the key has not caught up with the controls.
_UNSETTLED = ("starting", "following", "settling")


@bpy.app.handlers.persistent
def _settle_after_undo(*_args):
    """Undo and redo land on the steps that G, R, S (or a field) pushed during Live, when the
    key had not caught up with the controls yet: settle it there, so that every step undone to
    shows the shape the controls ask for (a running Live writes it at its next tick)."""
    for obj in bpy.data.objects:
        if obj.type != 'MESH' or obj.tetdeform_live.stat_state not in _UNSETTLED:
            continue
        running = _RUNNING.get(obj.name)
        if running is not None:
            running.resync()
            continue
        obj.tetdeform_live.stat_state = "left"
        if not helpers.is_bound(obj):
            continue
        try:
            # After an undo Blender 5.2 has not yet evaluated the step's world matrices: the
            # controls would be read where they were before it (the solve then unreachable).
            bpy.context.view_layer.update()
            # The key of this step is what Live wrote, recorded as the add-on's only when Live
            # ends (results.record_result_key): it is the add-on's all the same.
            results.record_result_key(obj)
            problem = gathering.gather(obj)
            results.apply_result(obj, problem, problem.solve())
        except (UserError, ValueError, RuntimeError):  # as Solve would say: left to it
            pass


class VIEW3D_PT_tetdeform_live(panels.Sidebar, Panel):
    bl_label = "Live"
    bl_parent_id = "VIEW3D_PT_tetdeform_solve"

    def draw(self, context):
        obj = context.active_object
        settings = obj.tetdeform_live
        layout = self.layout
        running = is_running(obj)
        layout.operator(OBJECT_OT_tetdeform_live.bl_idname,
                        text="Leave Live" if running else "Live",
                        icon='PAUSE' if running else 'REC', depress=running)
        layout.prop(settings, "budget", text="Budget (ms)")
        if settings.stat_updates:
            column = layout.column(align=True)
            for label, value in (("State", settings.stat_state),
                                 ("Updates", str(settings.stat_updates)),
                                 ("Median", f"{settings.stat_median_ms:.1f} ms")):
                split = column.split(factor=0.5)
                split.label(text=label)
                split.label(text=value)


_classes = (TetDeformLiveSettings, OBJECT_OT_tetdeform_live, VIEW3D_PT_tetdeform_live)
_register, _unregister = animation_io.registration(_classes, "tetdeform_live",
                                                   TetDeformLiveSettings)
_keymaps = []


def register():
    _register()
    bpy.app.handlers.undo_post.append(_settle_after_undo)
    bpy.app.handlers.redo_post.append(_settle_after_undo)
    keyconfig = bpy.context.window_manager.keyconfigs.addon
    if keyconfig is not None:  # None in background mode
        keymap = keyconfig.keymaps.new(name="Object Mode", space_type='EMPTY')
        item = keymap.keymap_items.new(OBJECT_OT_tetdeform_live.bl_idname, 'L', 'PRESS',
                                       ctrl=True, alt=True)
        _keymaps.append((keymap, item))


def unregister():
    for keymap, item in _keymaps:
        keymap.keymap_items.remove(item)
    _keymaps.clear()
    bpy.app.handlers.undo_post.remove(_settle_after_undo)
    bpy.app.handlers.redo_post.remove(_settle_after_undo)
    _unregister()
