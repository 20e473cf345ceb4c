# SPDX-License-Identifier: GPL-3.0-or-later
"""Transfer: a source object's shape keys given to the active object (Song & Liu, Sec. 5.3,
Eq. 7), tet by tet, so that the target deforms the way the source does with its own
proportions. Settings: Object.tetdeform_transfer.

Same Topology (the paper's case): source and target have the same vertices and faces (two
proportions of one character); the target's tets are the source's, filled flip-free inside the
target's surface (td.compatible_state). Overlap: any two bound objects whose rest shapes overlap
in the scene (a body and its clothing, a base mesh and a sculpted variant); the target's tet
vertices follow the source's deformation through the source's tets, and each target tet takes
the gradient of that map (td.transfer). The results are target shape keys named as the
source's; the mesh itself is never changed."""
import os
import time

import bpy
import numpy as np
from bpy.props import BoolProperty, EnumProperty, IntProperty, PointerProperty, StringProperty
from bpy.types import Operator, Panel, PropertyGroup

from . import animation_io, api, common, helpers, panels, results, shapes, stored_bind
from .common import UserError

# Overlap warns of target vertices farther outside the source than this fraction of its size
# (bounding-box diagonal): a shell just outside (clothing on a body) follows the nearest tets
# well and is not worth a warning on every transfer.
FAR_OUTSIDE = 0.02


class TetDeformTransferSettings(PropertyGroup):
    source: PointerProperty(
        name="Source", type=bpy.types.Object, poll=lambda self, ob: ob.type == 'MESH',
        description="The bound object whose shape keys are transferred to this one")
    shape_key: StringProperty(
        name="Key", description="The source's shape key to transfer (empty: all of its keys)")
    correspondence: EnumProperty(
        name="Match", default='COMPATIBLE',
        items=(('COMPATIBLE', "Same Topology",
                "Source and target have the same vertices and faces; the target takes the "
                "source's tets"),
               ('OVERLAP', "Overlap",
                "Any two bound objects overlapping in the scene: each target tet takes the "
                "deformation of the source where it lies")))
    point_caches: BoolProperty(
        name="Point Caches", default=True,
        description="With all keys, also transfer the source's PC2 point caches (Mesh Cache "
                    "modifiers, e.g. a baked sequence) frame by frame, into point caches of "
                    "this object beside the source's")
    # --- the last transfer, shown in the panel ---
    has_stats: BoolProperty(default=False)
    stat_keys: IntProperty(name="Keys")
    stat_seconds: StringProperty(name="Time")
    stat_unmatched: IntProperty(name="Unmatched Tets")
    stat_tets: IntProperty(name="Target Tets")
    stat_inverted: IntProperty(name="Inverted Tets")
    stat_volume: StringProperty(name="Volume Ratios")


# --- the two sides --------------------------------------------------------------------------

class Side:
    """One object of a transfer: its tet mesh in world coordinates (the solve frame plus the
    object's location, so that two objects meet where they stand in the scene), its embedding
    (cage binds), and the way back to its object space."""

    def __init__(self, obj, embedding=None):
        self.name, self.count = obj.name, len(obj.data.vertices)
        self.frame = common.solve_frame(obj)
        self.offset = np.array(obj.matrix_world.translation)
        self.embedding = embedding
        self.mesh = None

    @classmethod
    def bound(cls, obj, role):
        """The side of obj's stored bind (refused when obj is not bound or the bind is stale)."""
        try:
            object_mesh, embedding, _rest = stored_bind.load_current_bind(obj)
        except UserError as error:
            raise UserError(f"The {role} '{obj.name}': {error}") from None
        side = cls(obj, embedding)
        side.mesh = api.TetMesh(side.world(object_mesh.vertices), object_mesh.tets,
                                  object_mesh.num_surface_vertices)
        return side

    def world(self, object_points):
        """(n, 3) object-space points in world coordinates."""
        return self.frame.points(object_points) + self.offset

    def object_points(self, tet_positions):
        """The object's vertices (object space) at tet positions (world)."""
        points = (tet_positions[:self.count] if self.embedding is None
                  else self.embedding.apply(tet_positions))
        return self.frame.object_points(points - self.offset)


def _source(obj):
    source = obj.tetdeform_transfer.source
    if source is None:
        raise UserError("Pick the Source: the bound object whose keys to transfer")
    if source == obj:
        raise UserError("The source must be another object than the target (the "
                        "active object)")
    if not source.users_scene:
        raise UserError(f"The source '{source.name}' is in no scene (was it deleted?)")
    return source


def _source_keys(source, name):
    """[(key name, object-space positions)] of the source keys to transfer, checked; none for
    a source without keys (its point caches may be all it has)."""
    keys = source.data.shape_keys
    if name:
        chosen = keys.key_blocks.get(name) if keys is not None else None
        if chosen is None:
            raise UserError(f"The shape key '{name}' does not exist on "
                            f"'{source.name}'")
        if chosen == keys.reference_key:
            raise UserError(f"'{name}' is the Basis of '{source.name}': pick a key "
                            "that moves it (or none, for all of them)")
        blocks = [chosen]
    else:
        blocks = [] if keys is None else [k for k in keys.key_blocks if k != keys.reference_key]
    rest = helpers.vertex_positions(source.data)
    found = []
    for key in blocks:
        positions = helpers.shape_key_positions(key)
        common.check_finite(source, positions, f"the shape key '{key.name}'")
        if not np.array_equal(positions, rest):
            found.append((key.name, positions))
    return found


class SourceCache:
    """A PC2 point cache a Mesh Cache modifier of the source plays (a baked sequence)."""

    def __init__(self, modifier, path, start, rate, frames):
        self.modifier, self.path, self.start, self.rate = modifier, path, start, rate
        self.frames = frames  # (#samples, #V, 3) object space

    def target_path(self, target_name):
        """(path as stored in the target's modifier, absolute path) of the target's cache,
        beside the source's: relative to the .blend once it is saved, as a bake stores it, so
        that the project folder can move."""
        folder = os.path.dirname(self.path)
        path = os.path.join(folder, f"{bpy.path.clean_name(target_name)} {self.modifier}.pc2")
        return (bpy.path.relpath(path) if bpy.data.filepath else path), path


def _source_caches(source):
    """The point caches of the source's Mesh Cache modifiers (PC2 files that exist and fit)."""
    caches = []
    for modifier in source.modifiers:
        if modifier.type != 'MESH_CACHE' or modifier.cache_format != 'PC2':
            continue
        path = bpy.path.abspath(modifier.filepath)
        if not os.path.isfile(path):
            continue
        try:
            start, rate, frames = animation_io.read_pc2(path)
        except (OSError, ValueError) as error:
            raise UserError(f"The point cache of '{source.name}' ({modifier.name}) "
                            f"cannot be read: {error}") from None
        if frames.shape[1] != len(source.data.vertices):
            raise UserError(f"The point cache {path} has {frames.shape[1]} points, "
                            f"'{source.name}' {len(source.data.vertices)} vertices")
        caches.append(SourceCache(modifier.name, path, start, rate, frames))
    return caches


# --- the solve (worker thread) ------------------------------------------------------------

class TransferProblem:
    """One source key transferred; gathered on the main thread, solve() runs on the worker
    (through results.SolveJob) and touches no bpy data."""

    def __init__(self, source, target, label, surface, anchors, correspondence):
        self.source, self.target = source, target
        self.label, self.surface = label, surface
        self.anchors, self.correspondence = anchors, correspondence

    def solve(self, progress=None, cancel=None):
        deformed, _residual = shapes.tet_state(self.source.mesh, self.source.embedding,
                                               self.surface, self.label)
        result = api.transfer(self.source.mesh, deformed, self.target.mesh,
                                anchors=self.anchors, correspondence=self.correspondence,
                                cancel=cancel)
        if progress is not None:
            progress(1, result.stats["energy"])
        return result


class TransferRun:
    """Gathers the transfer, runs one job per source key and writes the target's keys."""

    cancel_message = "Transfer cancelled: nothing was changed"

    def __init__(self, context, obj):
        settings = obj.tetdeform_transfer
        source_obj = _source(obj)
        keys = _source_keys(source_obj, settings.shape_key)
        self.caches = [] if settings.shape_key or not settings.point_caches else \
            _source_caches(source_obj)
        if not keys and not self.caches:
            off = not settings.point_caches and any(m.type == 'MESH_CACHE'
                                                    for m in source_obj.modifiers)
            raise UserError(f"No shape key of '{source_obj.name}' moves it, and it plays no "
                            "point cache: nothing to transfer" + (
                                " (turn Point Caches on for its Mesh Cache)" if off else ""))
        self.source = Side.bound(source_obj, "source")
        self.correspondence = settings.correspondence.lower()
        if settings.correspondence == 'COMPATIBLE':
            self.target = self._compatible_target(obj, source_obj)
        else:
            self.target = Side.bound(obj, "target")
        anchors = None
        if obj.tetdeform.anchor_group:
            anchors = shapes.anchor_vertices(obj, self.target.embedding, obj.tetdeform,
                                             "anchor_group")
        if self.target.embedding is not None:  # shown smoothly, linear at the anchors
            self.target.embedding = self.target.embedding.smoothed(
                self.target.mesh, [] if anchors is None else anchors)
        shapes_to_do = [(f"the key '{name}'", points) for name, points in keys]
        for cache in self.caches:
            shapes_to_do += [(f"frame {cache.start + i * cache.rate:g} of {cache.modifier}", points)
                             for i, points in enumerate(cache.frames)]
        self.key_names = [name for name, _ in keys]
        self.problems = [TransferProblem(self.source, self.target, label,
                                         self.source.world(points), anchors, self.correspondence)
                         for label, points in shapes_to_do]
        self.object_name = obj.name
        self.total = len(self.problems)
        self.results = []
        self._started = time.perf_counter()

    def _compatible_target(self, obj, source_obj):
        """The target with the source's tets, its interior filled flip-free."""
        if self.source.embedding is not None:
            raise UserError("Same Topology gives the target the source's tets, so the "
                            f"source '{source_obj.name}' must be bound as a Mesh; for "
                            "a cage bind use Overlap")
        shapes.check_same_topology(source_obj, obj, "Same Topology needs a copy of the source "
                                                    "with only its vertices moved; use Overlap")
        rest = helpers.vertex_positions(obj.data)
        common.check_finite(obj, rest, f"'{obj.name}'")
        target = Side(obj)
        filled, _ = shapes.tet_state(self.source.mesh, None, target.world(rest),
                                     f"'{obj.name}' with the tets of '{source_obj.name}'")
        target.mesh = api.TetMesh(filled, self.source.mesh.tets,
                                    self.source.mesh.num_surface_vertices)
        return target

    def next_job(self):
        if len(self.results) == len(self.problems):
            return None
        self._job = results.SolveJob(self.problems[len(self.results)])
        self._job.start()
        return self._job

    def progress(self):
        return len(self.results)

    def accept(self, result):
        problem = self.problems[len(self.results)]
        # Apart, every target tet follows the nearest source tet by extrapolation, which may or
        # may not be solvable (it was on Blender 3.4's subdivided Suzanne, not on 5.2's): the
        # cause the user must hear is that the two do not overlap.
        if result.stats["unmatched"] == self.target.mesh.num_tets:
            raise UserError(f"'{self.target.name}' and '{self.source.name}' do not "
                            "overlap: Overlap needs the target's rest shape where the "
                            "source's is (move one onto the other)")
        if not result.ok:
            raise UserError(f"{problem.label[:1].upper() + problem.label[1:]} could not "
                            "be transferred "
                            f"without inverting a tet ({result.stats['message']}); "
                            "nothing was changed")
        self.results.append(result)

    def abort(self):
        pass

    def finish(self):
        obj = bpy.data.objects.get(self.object_name)
        if obj is None:
            raise UserError(f"'{self.object_name}' was deleted during the transfer")
        names = self.key_names
        points = [self.target.object_points(r.positions) for r in self.results]
        reports = []
        if names:
            animation_io.remove_keys(obj, [n for n in names if obj.data.shape_keys and
                                           n in obj.data.shape_keys.key_blocks])
            animation_io.add_keys(obj, names, points[:len(names)])
            source = bpy.data.objects.get(self.source.name)
            animated = animation_io.copy_key_animation(source, obj, names) if source else 0
            reports.append(('INFO', f"Transferred {len(names)} key(s) from '{self.source.name}' "
                                    f"to '{obj.name}': {', '.join(names)}"))
            if animated:
                reports.append(('INFO', f"{animated} key(s) keyed as in the source (a baked "
                                        "sequence plays on the target too)"))
        done = len(names)
        for cache in self.caches:
            frames = points[done:done + len(cache.frames)]
            done += len(cache.frames)
            stored, path = cache.target_path(obj.name)
            try:
                animation_io.write_pc2(path, frames, cache.start, cache.rate)
            except OSError as error:
                raise UserError(f"Cannot write the point cache {path}: "
                                f"{error.strerror}") from None
            animation_io.attach_mesh_cache(bpy.context, obj, cache.modifier, stored,
                                           int(round(cache.start)))
            reports.append(('INFO', f"Transferred the point cache {cache.modifier} "
                                    f"({len(frames)} frames) into {path}"))
        obj.data.update()
        settings = obj.tetdeform_transfer
        settings.has_stats = True
        settings.stat_keys = len(names)
        settings.stat_seconds = f"{time.perf_counter() - self._started:.2f} s"
        settings.stat_tets = self.target.mesh.num_tets
        settings.stat_unmatched = max(r.stats["unmatched"] for r in self.results)
        settings.stat_inverted = sum(r.stats["inverted"] for r in self.results)
        ratios = [r.stats["volume_ratio"] for r in self.results]
        settings.stat_volume = (", ".join(f"{v:.3f}" for v in ratios) if len(ratios) <= 3
                                else f"{min(ratios):.3f} to {max(ratios):.3f}")
        reach = max(r.stats["outside_distance"] for r in self.results)
        size = np.linalg.norm(np.ptp(self.source.mesh.vertices, axis=0))
        if reach > FAR_OUTSIDE * size:
            reports.append(('WARNING', f"{settings.stat_unmatched} of {settings.stat_tets} target "
                                       f"tets reach outside the source, up to {reach:.3g} "
                                       f"({reach / size:.0%} of its size), and follow it by "
                                       "extrapolation there: check those parts, or place the "
                                       "target over the source"))
        return reports


# --- operator and panel -------------------------------------------------------------------

class OBJECT_OT_tetdeform_transfer(animation_io.ModalJobs, common.MeshOperator, Operator):
    """Give this object the source's shape keys, deformed tet by tet the way the source is
    (Eq. 7); keys of the same name are replaced. Esc cancels"""
    bl_idname = "object.tetdeform_transfer"
    bl_label = "Transfer"
    bl_options = {'REGISTER', 'UNDO'}

    run_class = TransferRun


class VIEW3D_PT_tetdeform_transfer(panels.Sidebar, Panel):
    bl_label = "Transfer"
    bl_parent_id = "VIEW3D_PT_tetdeform"
    bl_options = {'DEFAULT_CLOSED'}

    def draw(self, context):
        layout = self.layout
        settings = context.active_object.tetdeform_transfer
        panels.labelled(layout, "Source", settings, "source")
        source = settings.source
        if source is not None and source.data.shape_keys is not None:
            panels.labelled(layout, "Key", settings, "shape_key",
                            (source.data.shape_keys, "key_blocks"))
        panels.labelled(layout, "Match", settings, "correspondence")
        if not settings.shape_key:
            layout.prop(settings, "point_caches")
        layout.operator("object.tetdeform_transfer", icon='SHAPEKEY_DATA')
        if settings.has_stats:
            animation_io.draw_figures(layout, [
                ("Keys", str(settings.stat_keys)), ("Time", settings.stat_seconds),
                ("Target tets", str(settings.stat_tets)),
                ("Unmatched", str(settings.stat_unmatched)),
                ("Inverted tets", str(settings.stat_inverted)),
                ("Volume", settings.stat_volume)])


_classes = (TetDeformTransferSettings, OBJECT_OT_tetdeform_transfer, VIEW3D_PT_tetdeform_transfer)

register, unregister = animation_io.registration(_classes, "tetdeform_transfer",
                                                 TetDeformTransferSettings)
