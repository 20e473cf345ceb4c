# SPDX-License-Identifier: GPL-3.0-or-later
"""Morph: the flip-free interpolation of compatible tet meshes (Song & Liu, Sec. 5.2) from a From
shape (Basis by default) through one or more To shapes (shape keys, or objects of the same
topology), as one slider the animator keys.

The in-betweens are solved on the bound tet mesh (td.compatible_state, or td.fit_cage for a cage
bind, then td.morph_sequence) under the Solve panel's metric and volume stiffness, and written
as shape keys '<name> 001'.. relative to Basis. Each is driven by the object's custom property
'<name>' (0..1) through a hat function of simple expressions, so neighbouring in-betweens
crossfade linearly and at each sample value the mesh is exactly that solved in-between. A
crossfade shrinks what turns between two in-betweens, so more are added where it would miss
the solved morph by more than the Crossfade Tolerance (checked at each gap's middle).
Clear Morph removes the keys, their drivers and the bake; Morph and the panel's button remove
the drivers left of in-betweens deleted by hand. Settings: Object.tetdeform_morph."""
import time

import bpy
import numpy as np
from bpy.props import (CollectionProperty, EnumProperty, FloatProperty, IntProperty,
                       PointerProperty, StringProperty, BoolProperty)
from bpy.types import Operator, Panel, PropertyGroup, UIList

from . import animation_io, api, common, helpers, panels, results, shapes, stored_bind
from .common import UserError

DEFAULT_NAME = "TetDeform Morph"


class TetDeformMorphTarget(PropertyGroup):
    """One To shape of the morph."""
    kind: EnumProperty(name="Kind", default='KEY',
                       items=(('KEY', "Shape Key", "A shape key of this object"),
                              ('OBJECT', "Object", "Another mesh object of the same topology "
                               "(its own vertex coordinates, as Join as Shapes takes them)")))
    shape_key: StringProperty(name="Shape Key", description="The shape key to morph to")
    object: PointerProperty(name="Object", type=bpy.types.Object,
                            poll=lambda self, ob: ob.type == 'MESH',
                            description="A mesh object of the same topology to morph to")


class TetDeformMorphSettings(PropertyGroup):
    from_key: StringProperty(name="From", description="The shape key the morph starts from "
                                                      "(empty: Basis)")
    targets: CollectionProperty(type=TetDeformMorphTarget)
    active_target: IntProperty(name="Active To", default=0)
    inbetweens: IntProperty(name="In-betweens", default=7, min=1, soft_max=48, max=500,
                            description="Solved in-betweens between each two shapes, at least: "
                                        "more are added where the slider's crossfade would "
                                        "miss the morph (Crossfade Tolerance)")
    crossfade_tolerance: FloatProperty(
        name="Crossfade Tolerance", default=1.0, min=0.0, soft_max=10.0, max=50.0,
        subtype='PERCENTAGE', precision=2,
        description="Largest volume error, of any tet and of the whole mesh, that the slider may "
                    "show between two in-betweens against the morph solved there (checked at "
                    "the middle of each gap); in-betweens are added where it is missed. 0: "
                    "exactly In-betweens")
    max_inbetweens: IntProperty(name="Max In-betweens", default=64, min=1, max=500,
                                description="At most this many in-betweens between each two "
                                            "shapes, each a shape key")
    anchor_group: StringProperty(name="Anchors", update=common.group_update("anchor_group"),
                                 description="Vertex group held at the blend of its positions "
                                 "in the shapes (optional: without anchors the morph is aligned "
                                 "rigidly to the blend)")
    anchor_group_identity: StringProperty(options={'HIDDEN'})  # common.IDENTITY
    name: StringProperty(name="Name", default=DEFAULT_NAME,
                         description="The slider (a custom property of the object) and the "
                                     "prefix of the in-between keys; morphing again replaces "
                                     "them")
    # --- the last morph, shown in the panel ---
    has_stats: BoolProperty(default=False)
    stat_samples: IntProperty(name="Samples")
    stat_seconds: FloatProperty(name="Time")
    stat_iterations: IntProperty(name="Iterations")
    stat_min_det: FloatProperty(name="Min det J", precision=5)
    stat_inverted: IntProperty(name="Inverted Tets")
    stat_residual: FloatProperty(name="Cage Residual", precision=6)
    stat_added: IntProperty(name="Added In-betweens")
    stat_checked: BoolProperty(name="Crossfade Checked")
    stat_crossfade_tet: FloatProperty(name="Crossfade Tet Error", precision=4)
    stat_crossfade_volume: FloatProperty(name="Crossfade Volume Error", precision=4)
    stat_crossfade_inverted: IntProperty(name="Crossfade Inverted Tets")
    stat_crossfade_met: BoolProperty(name="Crossfade Within Tolerance")


# --- the shapes ------------------------------------------------------------------------------

def _key(obj, name, role):
    keys = obj.data.shape_keys
    key = keys.key_blocks.get(name) if keys is not None else None
    if key is None:
        raise UserError(f"The {role} shape key '{name}' does not exist on '{obj.name}'")
    return key


def _target_shape(obj, target, number):
    """(label, object-space positions) of one To shape."""
    if target.kind == 'KEY':
        if not target.shape_key:
            raise UserError(f"To {number} has no shape key: pick one")
        return f"the key '{target.shape_key}'", helpers.shape_key_positions(
            _key(obj, target.shape_key, "To"))
    other = target.object
    if other is None:
        raise UserError(f"To {number} has no object: pick a mesh of the same topology")
    if other == obj:
        raise UserError(f"To {number} is '{obj.name}' itself: pick a shape key of it, "
                        "or another object")
    shapes.check_same_topology(obj, other, "a To object must be a copy of the mesh with only "
                               "its vertices moved")
    return f"the object '{other.name}'", helpers.vertex_positions(other.data)


def surface_shapes(obj, rest):
    """[(label, object-space positions)] of From and the To shapes, checked."""
    settings = obj.tetdeform_morph
    keys = obj.data.shape_keys
    if settings.from_key and (keys is None or settings.from_key != keys.reference_key.name):
        chain = [(f"the key '{settings.from_key}'",
                   helpers.shape_key_positions(_key(obj, settings.from_key, "From")))]
    else:
        chain = [("Basis", rest)]
    if len(settings.targets) == 0:
        raise UserError("No To shape: add a shape key (or an object of the same "
                        "topology) to morph to")
    own = set(animation_io.owned_keys(obj, settings.name.strip()))
    for number, target in enumerate(settings.targets, start=1):
        if target.kind == 'KEY' and target.shape_key in own:
            raise UserError(f"To {number} is the morph's own in-between "
                            f"'{target.shape_key}': pick a key of your own")
        chain.append(_target_shape(obj, target, number))
    for label, points in chain:
        common.check_finite(obj, points, label)
    for (label_a, a), (label_b, b) in zip(chain, chain[1:]):
        if np.array_equal(a, b):
            raise UserError(f"{label_a[:1].upper() + label_a[1:]} and {label_b} are "
                            "the same shape: nothing to morph")
    return chain


# --- the solve (worker thread) ------------------------------------------------------------

class MorphProblem:
    """Everything the morph needs, gathered on the main thread; solve() runs on the worker
    (through results.SolveJob) and touches no bpy data."""

    def __init__(self, mesh, embedding, surfaces, anchors, inbetweens, from_basis, metric,
                 labels=None, volume_stiffness=0.0, crossfade_tolerance=0.0,
                 max_inbetweens=None):
        self.mesh, self.surfaces = mesh, surfaces
        # Shown smoothly, linear at the anchors (cage vertices under a cage bind) they hold.
        self.embedding = (None if embedding is None else
                          embedding.smoothed(mesh, [] if anchors is None else anchors))
        self.labels = labels or [f"shape {i}" for i in range(len(surfaces))]
        self.anchors, self.from_basis, self.metric = anchors, from_basis, metric
        self.volume_stiffness, self.crossfade_tolerance = volume_stiffness, crossfade_tolerance
        segments = len(surfaces) - 1
        # Sample j at s = j / (inbetweens + 1): the states themselves at integer s, exactly.
        self.samples = [j / (inbetweens + 1) for j in range(segments * (inbetweens + 1) + 1)]
        self.max_samples = segments * ((max_inbetweens or inbetweens) + 1) + 1

    def _states(self):
        """Tet states and, under a cage, the residual (#P, 3) of each fitted state."""
        states, residuals = [], []
        for number, (label, surface) in enumerate(zip(self.labels, self.surfaces)):
            if number == 0 and self.from_basis:
                state, residual = self.mesh.vertices.copy(), np.zeros_like(surface)
            else:
                state, residual = shapes.tet_state(self.mesh, self.embedding, surface, label,
                                                   self.metric)
            states.append(state)
            residuals.append(residual)
        return states, residuals

    def solve(self, progress=None, cancel=None):
        started = time.perf_counter()
        states, residuals = self._states()
        # Reported on the scale of the samples asked for: refinement makes the total an estimate.
        count = len(self.samples)
        report = (None if progress is None else
                  (lambda done, total: progress(round(count * done / max(total, done, 1)), 0.0)
                   is not False))
        sequence = api.morph_sequence(self.mesh, states, self.samples, anchors=self.anchors,
                                      progress=report, cancel=cancel, metric=self.metric,
                                      volume_stiffness=self.volume_stiffness,
                                      crossfade_tolerance=self.crossfade_tolerance,
                                      max_samples=self.max_samples)
        return MorphOutcome(self, states, residuals, sequence, time.perf_counter() - started)


class MorphOutcome:
    def __init__(self, problem, states, residuals, sequence, seconds):
        self.problem, self.states, self.residuals = problem, states, residuals
        self.sequence, self.seconds = sequence, seconds
        self.quality = [api.metrics(problem.mesh, p, problem.metric) for p in sequence.positions]

    @property
    def complete(self):
        return self.sequence.ok

    def points(self, number):
        """Positions (#P, 3) of the object's vertices in sample `number`, in the solve frame:
        under a cage the embedded points plus the fitting residual blended in along the
        segment, so that the states themselves are met exactly."""
        problem = self.problem
        positions = self.sequence.positions[number]
        count = len(problem.surfaces[0])
        if problem.embedding is None:
            return positions[:count]
        s = self.sequence.samples[number]
        segment = min(int(np.floor(s)), len(self.states) - 2)
        t = s - segment
        residual = (1 - t) * self.residuals[segment] + t * self.residuals[segment + 1]
        return problem.embedding.apply(positions) + residual


# --- the run (main thread) ----------------------------------------------------------------

class MorphRun:
    """Gathers the morph, runs it as one job and writes keys, drivers and the slider."""

    cancel_message = "Morph cancelled: nothing was changed"

    def __init__(self, context, obj):
        settings = obj.tetdeform_morph
        self.name = morph_name(obj)
        animation_io.check_own_action(obj, self.name)  # the in-betweens' keyframes, if keyed
        object_mesh, embedding, rest = stored_bind.load_current_bind(obj)
        self.frame = common.solve_frame(obj)
        mesh = self.frame.tet_mesh(object_mesh)
        chain = surface_shapes(obj, rest)
        anchors = (shapes.anchor_vertices(obj, embedding, settings, "anchor_group")
                   if settings.anchor_group else None)
        solve = obj.tetdeform
        if solve.metric not in ('LSD', 'IMR'):
            raise UserError(f"Morph needs a metric with a barrier: set the Solve "
                            f"panel's Metric to LSD or IMR (it is {solve.metric})")
        if settings.max_inbetweens < settings.inbetweens:
            raise UserError(f"Max In-betweens ({settings.max_inbetweens}) is below "
                            f"In-betweens ({settings.inbetweens}): raise it")
        self.labels = [label for label, _ in chain]
        self.problem = MorphProblem(mesh, embedding, [self.frame.points(p) for _, p in chain],
                                    anchors, settings.inbetweens, chain[0][0] == "Basis",
                                    solve.metric.lower(), self.labels,
                                    volume_stiffness=solve.volume_stiffness,
                                    crossfade_tolerance=settings.crossfade_tolerance / 100.0,
                                    max_inbetweens=settings.max_inbetweens)
        self.object_name = obj.name
        self.total = len(self.problem.samples)
        self.outcome = None
        self._job = None

    def next_job(self):
        if self._job is not None:
            return None
        self._job = results.SolveJob(self.problem)
        self._job.start()
        return self._job

    def progress(self):
        return self._job.iteration if self._job is not None else 0

    def accept(self, outcome):
        sequence = outcome.sequence
        if not outcome.complete:
            raise UserError(
                f"The morph could not be solved without inverting a tet ({sequence.message}; "
                f"the slider is s / {len(self.labels) - 1}): give it more in-betweens or bind "
                "with more tets; nothing was changed")
        inverted = sum(q["inverted"] for q in outcome.quality)
        if inverted:
            raise UserError(f"The morph inverted {inverted} tets; nothing was changed")
        self.outcome = outcome

    def abort(self):
        pass

    def finish(self):
        obj = bpy.data.objects.get(self.object_name)
        if obj is None:
            raise UserError(f"'{self.object_name}' was deleted during the morph")
        outcome, problem = self.outcome, self.problem
        first = 1 if problem.from_basis else 0  # Basis itself needs no key
        values = outcome.sequence.samples
        numbers = list(range(first, len(values)))
        digits = max(3, len(str(numbers[-1])))
        names = [animation_io.key_name(self.name, j, digits) for j in numbers]
        points = [self.frame.object_points(outcome.points(j)) for j in numbers]
        remove_morph(obj, self.name)
        animation_io.add_keys(obj, names, points)
        animation_io.drive_keys(obj, names, self.name, list(values / (len(self.labels) - 1)),
                                first)
        _ensure_slider(obj, self.name)
        obj.data.update()
        self._store_stats(obj.tetdeform_morph)
        s = obj.tetdeform_morph
        chain = " -> ".join(self.labels)
        reports = [('INFO', f"Morph {chain}: {s.stat_samples} samples ({s.stat_added} added "
                            f"for the crossfade) in {s.stat_seconds:.2f} s, min det J "
                            f"{s.stat_min_det:.3g}, 0 inverted tets; slider '{self.name}' on "
                            f"'{obj.name}'")]
        if s.stat_checked and not s.stat_crossfade_met:
            reports.append(('WARNING', f"Max In-betweens reached: between in-betweens the "
                                       f"slider misses the morph by up to "
                                       f"{100 * s.stat_crossfade_tet:.2g}% of a tet's volume "
                                       f"({100 * s.stat_crossfade_volume:.2g}% of the whole, "
                                       f"{s.stat_crossfade_inverted} inverted tets); raise Max "
                                       "In-betweens or use Bake Morph"))
        return reports

    def _store_stats(self, settings):
        outcome = self.outcome
        settings.has_stats = True
        settings.stat_seconds = outcome.seconds
        settings.stat_iterations = sum(s.get("iterations", 0) for s in outcome.sequence.stats)
        settings.stat_min_det = min(q["min_det"] for q in outcome.quality)
        settings.stat_samples = len(outcome.sequence.samples)
        settings.stat_added = len(outcome.sequence.samples) - len(self.problem.samples)
        settings.stat_inverted = sum(q["inverted"] for q in outcome.quality)
        settings.stat_residual = max((float(np.linalg.norm(r, axis=1).max()) if len(r) else 0.0)
                                     for r in outcome.residuals)
        crossfade = outcome.sequence.crossfade
        settings.stat_checked = crossfade is not None
        if crossfade is not None:
            settings.stat_crossfade_tet = crossfade["tet"]
            settings.stat_crossfade_volume = crossfade["volume"]
            settings.stat_crossfade_inverted = crossfade["inverted"]
            settings.stat_crossfade_met = crossfade["met"]


def _ensure_slider(obj, name):
    """The custom property `name` (0..1) the in-betweens are driven by; kept if it exists."""
    if name not in obj.keys() or not isinstance(obj[name], float):
        obj[name] = 0.0
    obj.id_properties_ui(name).update(min=0.0, max=1.0, soft_min=0.0, soft_max=1.0,
                                      description="TetDeform morph: key this slider (0 From, "
                                                  "1 the last To)")


def remove_morph(obj, name):
    """Removes the in-between keys of the morph `name` with their drivers, and the drivers left
    of in-betweens deleted by hand (the slider and its keyframes stay, so that rerunning keeps
    the animation). Returns (keys, orphaned drivers) removed."""
    return animation_io.remove_owned(obj, name)


def morph_name(obj):
    """The morph's name (its slider and key prefix), refused when empty."""
    name = obj.tetdeform_morph.name.strip()
    if not name:
        raise UserError("Give the morph a Name (its slider and key prefix)")
    return name


# --- operators and panel ------------------------------------------------------------------

class OBJECT_OT_tetdeform_morph(animation_io.ModalJobs, common.MeshOperator, Operator):
    """Solve flip-free in-betweens from From through the To shapes and make them one slider
    (a custom property) to key; morphing again replaces them. Esc cancels"""
    bl_idname = "object.tetdeform_morph"
    bl_label = "Morph"
    bl_options = {'REGISTER', 'UNDO'}

    run_class = MorphRun


class OBJECT_OT_tetdeform_morph_clean(common.MeshOperator, Operator):
    """Remove the drivers left of the morph's in-between keys deleted by hand (each is invalid
    and reported on every evaluation); the other in-betweens stay"""
    bl_idname = "object.tetdeform_morph_clean"
    bl_label = "Remove Broken Drivers"
    bl_options = {'REGISTER', 'UNDO'}

    def execute(self, context):
        obj = context.active_object
        removed = animation_io.remove_orphaned(obj, obj.tetdeform_morph.name.strip())
        self.report({'INFO'}, f"Broken drivers removed from '{obj.name}': {removed}")
        return {'FINISHED'}


class OBJECT_OT_tetdeform_morph_target_add(common.MeshOperator, Operator):
    """Add a To shape: the active shape key (if it is not Basis or From)"""
    bl_idname = "object.tetdeform_morph_target_add"
    bl_label = "Add To Shape"
    bl_options = {'REGISTER', 'UNDO'}

    def execute(self, context):
        obj = context.active_object
        settings = obj.tetdeform_morph
        target = settings.targets.add()
        settings.active_target = len(settings.targets) - 1
        key = obj.active_shape_key
        keys = obj.data.shape_keys
        if key is not None and key != keys.reference_key and key.name != settings.from_key:
            target.shape_key = key.name
        return {'FINISHED'}


class OBJECT_OT_tetdeform_morph_target_remove(common.MeshOperator, Operator):
    """Remove the active To shape"""
    bl_idname = "object.tetdeform_morph_target_remove"
    bl_label = "Remove To Shape"
    bl_options = {'REGISTER', 'UNDO'}

    def execute(self, context):
        settings = context.active_object.tetdeform_morph
        if 0 <= settings.active_target < len(settings.targets):
            settings.targets.remove(settings.active_target)
            settings.active_target = max(0, settings.active_target - 1)
        return {'FINISHED'}


class OBJECT_UL_tetdeform_morph_targets(UIList):
    def draw_item(self, _context, layout, _data, item, _icon, _active_data, _active_prop, index):
        row = layout.row(align=True)
        row.label(text=f"{index + 1}")
        if item.kind == 'KEY':
            row.label(text=item.shape_key or "(no key)", icon='SHAPEKEY_DATA')
        else:
            row.label(text=item.object.name if item.object else "(no object)",
                      icon='OBJECT_DATA')


class VIEW3D_PT_tetdeform_morph(panels.Sidebar, Panel):
    bl_label = "Morph"
    bl_parent_id = "VIEW3D_PT_tetdeform"
    bl_options = {'DEFAULT_CLOSED'}

    def draw(self, context):
        layout = self.layout
        obj = context.active_object
        settings = obj.tetdeform_morph
        keys = obj.data.shape_keys
        if keys is not None:
            layout.prop_search(settings, "from_key", keys, "key_blocks", icon='SHAPEKEY_DATA')
        else:
            layout.label(text="From: Basis (add shape keys to morph to)", icon='SHAPEKEY_DATA')
        row = layout.row()
        row.template_list("OBJECT_UL_tetdeform_morph_targets", "", settings, "targets", settings,
                          "active_target", rows=2)
        column = row.column(align=True)
        column.operator("object.tetdeform_morph_target_add", text="", icon='ADD')
        column.operator("object.tetdeform_morph_target_remove", text="", icon='REMOVE')
        if 0 <= settings.active_target < len(settings.targets):
            target = settings.targets[settings.active_target]
            column = layout.column(align=True)
            column.row().prop(target, "kind", expand=True)
            if target.kind == 'KEY' and keys is not None:
                column.prop_search(target, "shape_key", keys, "key_blocks", text="To")
            elif target.kind == 'OBJECT':
                column.prop(target, "object", text="To")
        column = layout.column(align=True)
        column.prop(settings, "inbetweens")
        column.prop(settings, "crossfade_tolerance")
        row = column.row()
        row.active = settings.crossfade_tolerance > 0
        row.prop(settings, "max_inbetweens")
        layout.prop_search(settings, "anchor_group", obj, "vertex_groups", icon='PINNED')
        layout.prop(settings, "name")
        row = layout.row(align=True)
        row.operator("object.tetdeform_morph", icon='SHAPEKEY_DATA')
        row.operator("object.tetdeform_morph_clear", text="", icon='X')
        name = settings.name.strip()
        # Counted here, removed by the button or the next Morph: draw() cannot change data.
        broken = len(animation_io.orphaned_curves(obj, name)) if name else 0
        if broken:
            column = layout.column(align=True)
            column.alert = True
            column.label(text=f"Broken drivers: {broken} (in-betweens deleted by hand)",
                         icon='ERROR')
            column.operator("object.tetdeform_morph_clean", icon='TRASH')
        if name in obj.keys():
            layout.prop(obj, animation_io.property_path(name), text="Morph", slider=True)
        if settings.has_stats:
            rows = [("Samples", str(settings.stat_samples)),
                    ("Time", f"{settings.stat_seconds:.2f} s"),
                    ("Min det J", f"{settings.stat_min_det:.4g}"),
                    ("Inverted tets", str(settings.stat_inverted))]
            if settings.stat_checked:
                rows.append(("Added in-betweens", str(settings.stat_added)))
                rows.append(("Crossfade error", f"{100 * settings.stat_crossfade_tet:.2g}% tet, "
                                                f"{100 * settings.stat_crossfade_volume:.2g}% "
                                                "volume"))
                if not settings.stat_crossfade_met:
                    rows.append(("Crossfade", "over tolerance: Max In-betweens reached"))
            if settings.stat_residual > 0:
                rows.append(("Cage residual", f"{settings.stat_residual:.3g}"))
            animation_io.draw_figures(layout, rows)


_classes = (TetDeformMorphTarget, TetDeformMorphSettings, OBJECT_OT_tetdeform_morph,
            OBJECT_OT_tetdeform_morph_clean,
            OBJECT_OT_tetdeform_morph_target_add, OBJECT_OT_tetdeform_morph_target_remove,
            OBJECT_UL_tetdeform_morph_targets, VIEW3D_PT_tetdeform_morph)

register, unregister = animation_io.registration(_classes, "tetdeform_morph",
                                                 TetDeformMorphSettings)
