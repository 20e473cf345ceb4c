# SPDX-License-Identifier: GPL-3.0-or-later
"""Blender I/O shared by Bake Handles and Morph: sequences of shape keys the add-on owns (by
name), keyed or driven in bulk, the PC2 point cache and the Mesh Cache modifier reading it, the
evaluated mesh, and the modal runner of worker-thread jobs (progress bar, Esc)."""
import os
import re
import struct
import time

import bpy
import numpy as np

from . import common
from .common import UserError

_CONSTANT = 0  # index of 'CONSTANT' in Keyframe.interpolation (foreach_set takes the index)
PC2_MAGIC = b"POINTCACHE2\0"
_PC2_HEADER = struct.Struct("<12siiffi")  # magic, version, points, start, sample rate, samples


# --- shape keys the add-on owns --------------------------------------------------------------

def key_name(prefix, number, digits):
    return f"{prefix} {number:0{digits}d}"


def owned_keys(obj, prefix):
    """Names of obj's shape keys named '<prefix> <number>': the ones a bake or morph wrote."""
    keys = obj.data.shape_keys
    if keys is None:
        return []
    pattern = re.compile(re.escape(prefix) + r" -?\d+")
    return [k.name for k in keys.key_blocks if pattern.fullmatch(k.name)]


def _plays(animation, action, slot):
    """Whether animation data plays action (on 4.4+ its slot `slot`), as its own action or in
    an NLA strip."""
    if animation is None:
        return False
    played = [animation] + [strip for track in animation.nla_tracks for strip in track.strips]
    return any(p.action == action and (not SLOTTED_ACTIONS or p.action_slot == slot)
               for p in played)


def check_own_action(obj, prefix, names=()):
    """Refuses to write the keyframes of obj's shape keys `names` or remove those of its keys
    '<prefix> <number>' (what a bake or morph owns) when its shape keys' action (its slot, on
    4.4+) also plays on the shape keys of another object that has keys of those names: the
    keyframes would switch the other object's keys too."""
    keys = obj.data.shape_keys
    animation = keys.animation_data if keys is not None else None
    if animation is None or animation.action is None:
        return
    action = animation.action
    slot = animation.action_slot if SLOTTED_ACTIONS else None
    curves, owned = fcurves(keys), _value_paths(prefix)
    touched = {_value_path(name) for name in names} | {
        c.data_path for c in (curves if curves is not None else ()) if owned.fullmatch(c.data_path)}
    others = [other for other in bpy.data.shape_keys if other != keys
              and _plays(other.animation_data, action, slot)
              and touched & {_value_path(k.name) for k in other.key_blocks}]
    if others:
        users = [f"'{name}'" for other in others for name in
                 ([o.name for o in bpy.data.objects if o.data == other.user] or [other.user.name])]
        raise UserError(f"The shape keys of '{obj.name}' share the action '{action.name}' with "
                        f"{', '.join(users)}, whose keys '{prefix} ...' it would switch too. "
                        "Make the action single-user first: in the Dope Sheet's Shape Key "
                        f"Editor, with '{obj.name}' active, click the number next to the "
                        "action's name")


def _value_path(name):
    return f'key_blocks["{bpy.utils.escape_identifier(name)}"].value'


def _value_paths(prefix):
    """The data paths of the values of keys '<prefix> <number>' (owned_keys' names), as a
    pattern: their F-curves and drivers outlive keys removed by hand."""
    return re.compile(r'key_blocks\["' + re.escape(bpy.utils.escape_identifier(prefix))
                      + r' -?\d+"\]\.value')


def _remove_curves(keys, doomed):
    """Removes the F-curves and drivers of the Key datablock `keys` whose data path
    doomed(path) accepts."""
    animation = keys.animation_data
    if animation is None:
        return
    for curves in (fcurves(keys), animation.drivers):
        if curves is None:
            continue
        for curve in [c for c in curves if doomed(c.data_path)]:
            curves.remove(curve)
    # Untagged, the next evaluation still runs the evaluated copy's removed drivers (and
    # reports those of missing keys as invalid once more).
    keys.update_tag()


def remove_keys(obj, names):
    """Removes the shape keys `names` with their F-curves and drivers; other keys stay."""
    keys = obj.data.shape_keys
    if keys is None or not names:
        return
    _remove_curves(keys, {_value_path(name) for name in names}.__contains__)
    for name in names:
        obj.shape_key_remove(keys.key_blocks[name])


def orphaned_curves(obj, prefix):
    """The F-curves and drivers left of keys '<prefix> <number>' that are gone: Blender 3.4's
    shape_key_remove (the UI's too) keeps a removed key's animation, and its driver is then
    invalid, reported whenever the dependency graph is rebuilt."""
    keys = obj.data.shape_keys
    if keys is None or keys.animation_data is None:
        return []
    pattern, present = _value_paths(prefix), {_value_path(k.name) for k in keys.key_blocks}
    return [curve for curves in (fcurves(keys), keys.animation_data.drivers)
            if curves is not None for curve in curves
            if curve.data_path not in present and pattern.fullmatch(curve.data_path)]


def remove_orphaned(obj, prefix):
    """Removes what orphaned_curves finds; returns how many F-curves and drivers."""
    orphans = orphaned_curves(obj, prefix)
    paths = {curve.data_path for curve in orphans}
    if paths:
        _remove_curves(obj.data.shape_keys, paths.__contains__)
    return len(orphans)


def remove_owned(obj, prefix):
    """Removes obj's keys '<prefix> <number>' with their F-curves and drivers, and those left
    of such keys removed by hand (orphaned_curves); other keys and their animation stay.
    Returns (keys, orphaned curves) removed."""
    orphans = remove_orphaned(obj, prefix)
    names = owned_keys(obj, prefix)
    remove_keys(obj, names)
    return len(names), orphans


def property_path(name):
    """The data path of the custom property `name`."""
    return f'["{bpy.utils.escape_identifier(name)}"]'


def remove_property(id_data, name):
    """Removes id_data's custom property `name` with the F-curve animating it (the action and
    its other F-curves stay); False if there was none."""
    if name not in id_data.keys():
        return False
    curves = fcurves(id_data)
    curve = curves.find(property_path(name)) if curves is not None else None
    if curve is not None:
        curves.remove(curve)
    del id_data[name]
    return True


def add_keys(obj, names, positions):
    """New shape keys `names` relative to Basis holding positions[i] (#V, 3) each."""
    if obj.data.shape_keys is None:
        obj.shape_key_add(name="Basis", from_mix=False)
    basis = obj.data.shape_keys.reference_key
    made = []
    for name, points in zip(names, positions):
        key = obj.shape_key_add(name=name, from_mix=False)
        key.relative_key = basis
        key.data.foreach_set("co", np.ascontiguousarray(points, dtype=np.float32).ravel())
        key.value = 0.0
        made.append(key)
    obj.data.update()
    return made


# --- F-curves of an ID, whatever the Blender ------------------------------------------------

# Blender 4.4 made actions slotted: an action's F-curves live in a channelbag per slot (on a
# keyframe strip of a layer), and the ID animated by it names its slot; 5.0 removed the legacy
# Action.fcurves, which read the first slot's. Before 4.4 the F-curves are the action's own.
# (4.3 has the slot types already, behind an experimental flag: the version decides.)
SLOTTED_ACTIONS = bpy.app.version >= (4, 4, 0)


def channels(id_data, create=False):
    """What holds the F-curves (.fcurves) and their groups (.groups) animating id_data (an
    Object, a Key...): its action's channelbag for its slot on Blender 4.4+, the action itself
    before. With create, what is missing (action; slot, layer, keyframe strip, channelbag) is
    made; without, None if id_data is not animated by an action."""
    animation = id_data.animation_data
    if animation is None or animation.action is None:
        if not create:
            return None
        animation = animation or id_data.animation_data_create()
        animation.action = bpy.data.actions.new(f"{id_data.name}Action")
    action = animation.action
    if not SLOTTED_ACTIONS:
        return action
    slot = animation.action_slot
    if slot is None:
        if not create:
            return None
        slot = action.slots.new(id_data.id_type, id_data.name)
        animation.action_slot = slot
    strip = next((s for layer in action.layers for s in layer.strips if s.type == 'KEYFRAME'),
                 None)
    if strip is None:
        if not create:
            return None
        layer = action.layers[0] if len(action.layers) else action.layers.new("Layer")
        strip = layer.strips.new(type='KEYFRAME')
    return strip.channelbag(slot, ensure=create)


def fcurves(id_data):
    """The F-curves animating id_data (see channels), or None if it has no action."""
    owner = channels(id_data)
    return None if owner is None else owner.fcurves


def new_fcurve(owner, data_path, group):
    """A new F-curve at data_path in owner (from channels), in the channel group `group`."""
    if not SLOTTED_ACTIONS:
        return owner.fcurves.new(data_path, action_group=group)
    curve = owner.fcurves.new(data_path)  # 4.4's new() takes no group yet
    curve.group = owner.groups.get(group) or owner.groups.new(group)
    return curve


def evaluated_property(context, id_data, name):
    """id_data's custom property `name` at the current frame as the animation system gives it
    (its action, NLA strips and drivers alike): the evaluated copy's value."""
    return float(id_data.evaluated_get(context.evaluated_depsgraph_get())[name])


def key_frames(obj, names, frames):
    """Keys the values of shape keys names[i] so that exactly one of them is 1 at each frame:
    names[i] at frames[i] (and the first before, the last after the range), CONSTANT
    interpolation. The keyframes are inserted in bulk, three (or two) per key."""
    owner = channels(obj.data.shape_keys, create=True)
    last = len(names) - 1
    for i, (name, frame) in enumerate(zip(names, frames)):
        points = [(frame, 1.0)]
        if i > 0:
            points.insert(0, (frames[i - 1], 0.0))
        if i < last:
            points.append((frames[i + 1], 0.0))
        curve = new_fcurve(owner, _value_path(name), "TetDeform")
        curve.keyframe_points.add(len(points))
        curve.keyframe_points.foreach_set("co", np.ravel(points).astype(np.float32))
        curve.keyframe_points.foreach_set("interpolation", [_CONSTANT] * len(points))
        curve.update()


def copy_key_animation(source, target, names):
    """Gives target's shape keys `names` the keyframes of the source's keys of the same name
    (value, handles, interpolation; in bulk), e.g. the per-frame keys of a baked sequence;
    keys whose source value is not animated stay as they are. Returns how many were copied."""
    curves = fcurves(source.data.shape_keys)
    if curves is None:
        return 0
    copied = 0
    for name in names:
        curve = curves.find(_value_path(name))
        if curve is None or not len(curve.keyframe_points):
            continue
        owner = channels(target.data.shape_keys, create=True)
        old = owner.fcurves.find(_value_path(name))
        if old is not None:
            owner.fcurves.remove(old)
        new = new_fcurve(owner, _value_path(name), "TetDeform")
        count = len(curve.keyframe_points)
        new.keyframe_points.add(count)
        for attribute, width in (("co", 2), ("handle_left", 2), ("handle_right", 2),
                                 ("interpolation", 1)):
            values = np.empty(count * width, dtype=np.float32 if width == 2 else np.int32)
            curve.keyframe_points.foreach_get(attribute, values)
            new.keyframe_points.foreach_set(attribute, values)
        new.update()
        copied += 1
    return copied


def drive_keys(obj, names, property_name, knots, first):
    """Drives shape keys names[i] by the object's custom property `property_name` (clamped to
    0..1) through a hat from knots[first + i - 1] up to 1 at knots[first + i] and down to
    knots[first + i + 1] (knots: the slider values of every sample, ascending, from 0 to 1;
    first: the knot of names[0], 1 when the first sample is Basis and has no key), so that
    neighbouring keys crossfade linearly however the samples are spaced and a key is exactly 1
    at its own knot. Simple expressions (no Python), so the drivers run in files opened without
    Auto Run Python Scripts."""
    keys = obj.data.shape_keys
    knots = [float(k) for k in knots]  # numpy 2's repr of its floats is a call: not simple
    for number, name in enumerate(names, start=first):
        curve = keys.key_blocks[name].driver_add("value")
        driver = curve.driver
        driver.type = 'SCRIPTED'
        variable = driver.variables.new()
        variable.name = "u"
        variable.type = 'SINGLE_PROP'
        target = variable.targets[0]
        target.id_type = 'OBJECT'
        target.id = obj
        target.data_path = property_path(property_name)
        centre, u = knots[number], "min(max(u, 0), 1)"
        sides = []
        if number > 0:
            left = knots[number - 1]
            sides.append(f"({u} - {left!r}) / {centre - left!r}")
        if number + 1 < len(knots):
            right = knots[number + 1]
            sides.append(f"({right!r} - {u}) / {right - centre!r}")
        hat = sides[0] if len(sides) == 1 else f"min({sides[0]}, {sides[1]})"
        driver.expression = f"max(0, min(1, {hat}))"
        for modifier in list(curve.modifiers):  # driver_add puts a Generator on a new curve
            curve.modifiers.remove(modifier)


# --- point cache ---------------------------------------------------------------------------

def write_pc2(path, frames, start_frame, sample_rate=1.0):
    """Writes frames (a list of (#V, 3) arrays) as a PC2 point cache."""
    count = len(frames[0]) if frames else 0
    folder = os.path.dirname(path)
    if folder:
        os.makedirs(folder, exist_ok=True)
    with open(path, "wb") as f:
        f.write(_PC2_HEADER.pack(PC2_MAGIC, 1, count, float(start_frame), float(sample_rate),
                                 len(frames)))
        for points in frames:
            f.write(np.ascontiguousarray(points, dtype="<f4").tobytes())


def read_pc2(path):
    """(start frame, sample rate, (#samples, #V, 3) float32) of a PC2 file."""
    with open(path, "rb") as f:
        magic, version, count, start, rate, samples = _PC2_HEADER.unpack(f.read(_PC2_HEADER.size))
        if magic != PC2_MAGIC or version != 1:
            raise ValueError(f"{path} is not a PC2 point cache")
        data = np.fromfile(f, dtype="<f4", count=samples * count * 3)
    return start, rate, data.reshape(samples, count, 3)


def attach_mesh_cache(context, obj, name, path, frame_start):
    """obj's Mesh Cache modifier `name` (made if missing, first in the stack) playing the PC2
    file at path from frame_start, frame by frame."""
    modifier = obj.modifiers.get(name)
    if modifier is None or modifier.type != 'MESH_CACHE':
        modifier = obj.modifiers.new(name, 'MESH_CACHE')
    modifier.cache_format = 'PC2'
    modifier.filepath = path
    modifier.time_mode = 'FRAME'
    modifier.play_mode = 'SCENE'
    modifier.frame_start = frame_start
    modifier.frame_scale = 1.0
    modifier.deform_mode = 'OVERWRITE'
    modifier.forward_axis, modifier.up_axis = 'POS_Y', 'POS_Z'  # the file is in object space
    if obj.modifiers[0] != modifier:
        with context.temp_override(object=obj, active_object=obj):
            bpy.ops.object.modifier_move_to_index(modifier=modifier.name, index=0)
    return modifier


def remove_modifier(obj, name, kind):
    modifier = obj.modifiers.get(name)
    if modifier is not None and modifier.type == kind:
        obj.modifiers.remove(modifier)


# --- reading back --------------------------------------------------------------------------

def evaluated_positions(context, obj):
    """(#V, 3) object-space positions of obj as evaluated (keys, drivers, modifiers)."""
    mesh = obj.evaluated_get(context.evaluated_depsgraph_get()).data
    co = np.empty(len(mesh.vertices) * 3, dtype=np.float32)
    mesh.vertices.foreach_get("co", co)
    return co.reshape(-1, 3).astype(np.float64)


# --- panels ------------------------------------------------------------------------------

def draw_figures(layout, rows):
    """(label, text) rows as a two-column grid, like the Last Solve panel."""
    grid = layout.grid_flow(row_major=True, columns=2, even_columns=True, align=True)
    for label, value in rows:
        grid.label(text=label)
        grid.label(text=value)


# --- registration --------------------------------------------------------------------------

def registration(classes, attribute, settings_type):
    """(register, unregister) of a module's classes, with its settings as Object.<attribute>."""
    def register():
        for cls in classes:
            bpy.utils.register_class(cls)
        setattr(bpy.types.Object, attribute, bpy.props.PointerProperty(type=settings_type))

    def unregister():
        delattr(bpy.types.Object, attribute)
        for cls in reversed(classes):
            bpy.utils.unregister_class(cls)
    return register, unregister


# --- running jobs ---------------------------------------------------------------------------

# The runs in the window, for the panels: object name -> [operator bl_idname, status text,
# whether a panel showed it since the last status].
RUNNING = {}
# The status bar and a panel showing it are redrawn at most this often (seconds): each redraw is
# a redraw of the window, ~0.15 s of CPU under Xvfb's software GL, taken from the solver.
STATUS_INTERVAL = 1.0
# How often the modal run looks at its job (seconds).
POLL_INTERVAL = 0.02


def running_status(obj, operator):
    """The status of operator's run on obj in the window ("frame 3 of 24, about 5 s left"), or
    None when it runs on nothing of obj. Called by the panel that shows it."""
    entry = RUNNING.get(obj.name)
    if entry is None or entry[0] != operator:
        return None
    entry[2] = True
    return entry[1]


def time_left(fraction, elapsed):
    """', about N s left' after `elapsed` seconds for `fraction` of the work, or ''."""
    if not 0 < fraction < 1 or elapsed < 1.0:
        return ""
    seconds = elapsed * (1 - fraction) / fraction
    return (f", about {max(round(seconds), 1)} s left" if seconds < 90 else
            f", about {round(seconds / 60)} min left")


class ObjectRuns:
    """The runs of several selected objects as one run of ModalJobs: the active object's first,
    their jobs one after the other, one progress bar over all their frames, and their reports
    together, each naming its object (and its own time: runs have other_seconds, the time spent
    on the others). Each object solves and writes as it would alone: one that fails while
    solving or writing is reported, and the others go on (what was solved is not thrown away);
    the bake fails only when all of them do."""

    def __init__(self, runs, errors):
        self.runs, self._errors = runs, errors
        self.total = sum(run.total for run in runs)
        self.cancel_message = runs[0].cancel_message
        self._current = 0
        self._failed = {}  # run index -> why it failed
        self._since = None  # when the current run's job started

    def _charge_others(self, number, since):
        """Counts the time from since on as spent on run `number` only."""
        seconds = time.perf_counter() - since
        for other, run in enumerate(self.runs):
            if other != number:
                run.other_seconds += seconds

    def _fail(self, error):
        run = self.runs[self._current]
        run.abort()
        self._failed[self._current] = str(error)
        self._current += 1

    def next_job(self):
        while self._current < len(self.runs):
            try:
                job = self.runs[self._current].next_job()
            except self._errors as error:
                self._fail(error)
                continue
            if job is not None:
                self._since = time.perf_counter()
                return job
            self._current += 1
        return None

    def accept(self, outcome):
        self._charge_others(self._current, self._since)
        try:
            self.runs[self._current].accept(outcome)
        except self._errors as error:
            self._fail(error)

    def progress(self):
        done = sum(run.total for run in self.runs[:self._current])
        if self._current < len(self.runs):
            done += self.runs[self._current].progress()
        return done

    def status(self):
        number = min(self._current, len(self.runs) - 1)
        run = self.runs[number]
        done = int(self.progress())
        return (f"frame {min(done + 1, self.total)} of {self.total} ('{run.object_name}', "
                f"object {number + 1} of {len(self.runs)})")

    def finish(self):
        reports, failed = [], []
        for number, run in enumerate(self.runs):
            name = f"'{run.object_name}'"
            since = time.perf_counter()
            try:
                if number in self._failed:
                    raise UserError(self._failed[number])
                reports += [(level, f"{name}: {message}") for level, message in run.finish()]
            except self._errors as error:
                run.abort()
                failed.append(f"{name}: {error}")
            self._charge_others(number, since)
        if len(failed) == len(self.runs):
            raise UserError("; ".join(failed))
        return reports + [('ERROR', message) for message in failed]

    def abort(self):
        for run in self.runs:
            run.abort()

    @property
    def object_names(self):
        return [run.object_name for run in self.runs]


class ModalJobs:
    """Mixin of an operator that runs a run object (run_class): a sequence of worker-thread jobs
    (results.SolveJob or anything with start/done/cancel/outcome/iteration) prepared and
    applied on Blender's main thread. The run supplies:

        next_job()           the next started job, or None when there is nothing left
        accept(outcome)      takes a finished job's outcome (may raise)
        progress()           a number for the progress bar, 0..run.total
        finish()             writes what was accepted; returns (level, message) reports
        abort()              on Esc or an error: puts back what the run changed meanwhile
        cancel_message       reported on Esc
        status()             optional: where the run is, for the status bar ("frame 3 of 24")
        tells_time           optional: True when status() says the time itself (no time left
                             added from progress)
        object_name          optional: the object it runs on, whose panel shows the status
        object_names         optional: the objects, when it runs on several

    With several_objects, the operator runs on every selected mesh object the run class
    applies to (run_class.applies(obj)), the active object first, as one ObjectRuns; the class
    may read what all of them need in one pass (run_class.prepare(context, runs)). An error
    while the runs are made or prepared refuses the whole operator before anything is solved,
    naming the object: nothing is changed, and nothing solved is lost.

    execute() runs it synchronously (scripts, background); invoke() modally with Esc, the status
    bar (and the run's panel) saying where it is and the time left."""

    _errors = (UserError, ValueError, RuntimeError)

    run_class = None  # the operator's run: run_class(context, active mesh object)
    several_objects = False

    def make_run(self, context):
        obj = common.mesh_object(context, self.writes_object)
        if obj.mode != 'OBJECT':  # Edit-mode changes reach the mesh and keys only then
            bpy.ops.object.mode_set(mode='OBJECT')
        if not self.several_objects:
            return self.run_class(context, obj)
        objects = common.selected_meshes(context, self.run_class.applies)
        runs = []
        for other in objects:
            try:
                checked = common.checked_mesh_object(other, self.writes_object)
                runs.append(self.run_class(context, checked))
            except UserError as error:
                raise self._named(error, other.name, len(objects)) from None
        prepare = getattr(self.run_class, "prepare", None)
        if prepare is not None:
            try:
                prepare(context, runs)
            except UserError as error:
                raise self._named(error, error.object_name or obj.name, len(objects)) from None
        return runs[0] if len(runs) == 1 else ObjectRuns(runs, self._errors)

    @staticmethod
    def _named(error, name, count):
        if count == 1:
            return error
        return UserError(f"'{name}': {error}. Nothing was changed")

    def _report_all(self, reports):
        for level, message in reports:
            self.report({level}, message)
        return {'FINISHED'}

    def execute(self, context):
        wm = context.window_manager
        try:
            run = self.make_run(context)
        except self._errors as error:
            self.report({'ERROR'}, str(error))
            return {'CANCELLED'}
        wm.progress_begin(0, run.total)
        try:
            job = run.next_job()
            while job is not None:
                wm.progress_update(run.progress())
                run.accept(job.outcome())
                job = run.next_job()
            return self._report_all(run.finish())
        except self._errors as error:
            run.abort()
            self.report({'ERROR'}, str(error))
            return {'CANCELLED'}
        finally:
            wm.progress_end()

    def invoke(self, context, _event):
        if context.window is None:
            return self.execute(context)
        try:
            self._run = self.make_run(context)
        except self._errors as error:
            self.report({'ERROR'}, str(error))
            return {'CANCELLED'}
        try:
            self._job = self._run.next_job()
        except self._errors as error:
            self._run.abort()
            self.report({'ERROR'}, str(error))
            return {'CANCELLED'}
        if self._job is None:
            return self._report_all(self._run.finish())
        wm = context.window_manager
        wm.progress_begin(0, self._run.total)
        self._timer = wm.event_timer_add(POLL_INTERVAL, window=context.window)
        wm.modal_handler_add(self)
        self._started = self._shown = time.monotonic()
        self._status = None
        self._names = getattr(self._run, "object_names", None) or \
            [getattr(self._run, "object_name", None)]
        self._show_status(context)
        return {'RUNNING_MODAL'}

    def _show_status(self, context):
        """Says where the run is in the status bar and its panel (on change only: each call
        redraws the window)."""
        status = self._run.status() if hasattr(self._run, "status") else "running"
        if not getattr(self._run, "tells_time", False):
            status += time_left(self._run.progress() / self._run.total,
                                time.monotonic() - self._started)
        if status == self._status:
            return
        first = self._status is None
        self._status = status
        context.workspace.status_text_set(f"{self.bl_label}: {status}... Esc to cancel")
        # The sidebar is redrawn for a panel that shows the status (the first time, to find out;
        # a sidebar on another tab has nothing to show, and redrawing it costs as much).
        shown = any(RUNNING[name][2] for name in self._names if name in RUNNING)
        for name in self._names:  # the class's idname: an instance's is 'OBJECT_OT_...'
            RUNNING[name] = [type(self).bl_idname, status, False]
        if first or shown:
            self._redraw_sidebars(context)

    @staticmethod
    def _redraw_sidebars(context):
        for area in context.window.screen.areas:
            if area.type == 'VIEW_3D':
                for region in area.regions:
                    if region.type == 'UI' and region.width > 1:
                        region.tag_redraw()

    def _end(self, context):
        wm = context.window_manager
        wm.event_timer_remove(self._timer)
        wm.progress_end()
        context.workspace.status_text_set(None)
        for name in self._names:
            RUNNING.pop(name, None)
        self._redraw_sidebars(context)

    def modal(self, context, event):
        if event.type == 'ESC':
            self._job.cancel()
            self._end(context)
            self._run.abort()
            self.report({'WARNING'}, self._run.cancel_message)
            return {'CANCELLED'}
        if event.type == 'TIMER':
            context.window_manager.progress_update(self._run.progress())
            if time.monotonic() - self._shown >= STATUS_INTERVAL:
                self._shown = time.monotonic()
                self._show_status(context)
            if self._job.done:
                return self._step(context)
        return {'PASS_THROUGH'} if event.type in common.NAVIGATION else {'RUNNING_MODAL'}

    def _step(self, context):
        try:
            self._run.accept(self._job.outcome())
            self._job = self._run.next_job()
            if self._job is not None:
                return {'RUNNING_MODAL'}
            self._end(context)
            return self._report_all(self._run.finish())
        except self._errors as error:
            self._end(context)
            self._run.abort()
            self.report({'ERROR'}, str(error))
            return {'CANCELLED'}
