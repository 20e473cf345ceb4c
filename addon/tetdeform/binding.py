# SPDX-License-Identifier: GPL-3.0-or-later
"""Bind: the tet mesh (or the cage and the embedding) of every selected mesh object, and what a
Mesh bind will cost. Blender's main thread reads each mesh and stores each bind; the surface
check and the tets or cage are built on a worker thread (numpy and the native module only), so
that the window stays live, with a progress bar and Esc."""
import time

import bpy
import numpy as np
from bpy.types import Operator

from . import animation_io, api, common, helpers, mesher, results
from .common import UserError

# A cage leaving more than this fraction of the vertices outside is refused at bind.
_MAX_OUTSIDE = 0.25
# What each Bind mode is called in reports and in the panel.
KIND_LABELS = {'TETRAHEDRALIZE': "mesh", 'VOXEL_CAGE': "voxel cage", 'CAGE_OBJECT': "cage object"}


# --- what a bind costs ----------------------------------------------------------------------
# Fitted to UV spheres of 4k to 400k surface triangles bound as a mesh at Quality 2 with no Max
# Vol. (scripts/bench_bind.py, bench/results/bind.jsonl; docs/addon.md, "What a bind costs", has
# the table and how far off the fit is): tets a * triangles**b (within 1.3%); the Bind's seconds
# a * tets**b (the quickest of each sphere's runs on the shared 2-core machine, within 33%); the
# memory a Solve adds, per tet.
_TETS_FIT = (2.07, 1.025)
_SECONDS_FIT = (2.0e-5, 1.078)
_SOLVE_KB_PER_TET = 1.5
# TetGen's tets at other Qualities, relative to Quality 2 (the same within 1% on 16k and 40k
# triangles); outside 1.2 to 4 the nearest.
_QUALITY_FACTORS = ((1.2, 2.12), (1.5, 1.31), (2.0, 1.0), (3.0, 0.74), (4.0, 0.62))
# A Max Vol. v adds about this many tets times the mesh's share of its bounding box over v.
_VOLUME_TETS = 1.5
# The default Voxel Cage's bind: seconds, a constant and per surface vertex (the embedding).
_CAGE_SECONDS = (0.2, 1.7e-6)
# From this estimate on the panel gives the cost and offers the cage.
DENSE_TETS = 100_000


def box_share(V, F):
    """The share of its bounding box the closed surface V (#V, 3), F (#F, 3) encloses."""
    a, b, c = (V[F[:, i]] for i in range(3))
    volume = abs(float(np.einsum("ij,ij->", a, np.cross(b, c)))) / 6.0
    box = float(np.prod(V.max(axis=0) - V.min(axis=0))) if len(V) else 0.0
    return volume / box if box > 0 else 0.0


def estimated_tets(triangles, quality, max_volume, share):
    """Tets TetGen makes for a closed surface of this many triangles at this Quality and Max
    Vol. (a fraction of the bounding box, 0: none), the surface enclosing the share `share` of
    its bounding box."""
    a, b = _TETS_FIT
    qualities, factors = zip(*_QUALITY_FACTORS)
    tets = a * triangles ** b * float(np.interp(quality, qualities, factors))
    return tets + (_VOLUME_TETS * share / max_volume if max_volume > 0 else 0.0)


def mesh_seconds(tets):
    """Seconds of a bind that fills a surface with this many tets."""
    a, b = _SECONDS_FIT
    return a * max(tets, 1.0) ** b


def voxel_cage_seconds(vertices):
    """Seconds of a Voxel Cage bind of a mesh of this many vertices."""
    return _CAGE_SECONDS[0] + _CAGE_SECONDS[1] * vertices


def _triangles(mesh):
    # Blender fans each n-gon into n - 2 triangles: no triangulation needed to count them.
    return len(mesh.loops) - 2 * len(mesh.polygons)


_shares = {}


def _box_share(obj):
    """box_share of obj's mesh, computed once per mesh and vertex and face count (panel
    redraws ask for it, a Max Vol. only)."""
    mesh = obj.data
    key = (mesh.as_pointer(), len(mesh.vertices), len(mesh.polygons))
    if key not in _shares:
        if len(_shares) > 64:
            _shares.clear()
        _shares[key] = box_share(*helpers.object_surface(obj))
    return _shares[key]


class MeshBindCost:
    """What binding obj as a Mesh (its current surface and settings) will take: tets, seconds,
    the memory a Solve then adds (MB), and the seconds of a Voxel Cage bind instead."""

    def __init__(self, obj):
        settings = obj.tetdeform
        share = _box_share(obj) if settings.max_volume > 0 else 0.0
        self.tets = estimated_tets(_triangles(obj.data), settings.quality, settings.max_volume,
                                   share)
        self.seconds = mesh_seconds(self.tets)
        self.solve_mb = _SOLVE_KB_PER_TET * self.tets / 1024.0
        self.cage_seconds = voxel_cage_seconds(len(obj.data.vertices))
        self.time_limit = settings.bind_time_limit

    @property
    def dense(self):
        return self.tets >= DENSE_TETS

    def sentence(self):
        """'About 1.1M tets: ~99 s to bind, ~1.6 GB to solve. A Voxel Cage binds in ~1 s'."""
        text = (f"About {_count(self.tets)} tets: ~{_duration(self.seconds)} to bind, "
                f"~{_megabytes(self.solve_mb)} to solve")
        if self.seconds > self.time_limit:
            text += f", more than the Time Limit ({self.time_limit:g} s)"
        return text + f". A Voxel Cage binds in ~{_duration(self.cage_seconds)}"


def _count(n):
    if n >= 1e6:
        return f"{n / 1e6:.1f}M"
    return f"{n / 1e3:.0f}k" if n >= 1e4 else f"{n:.0f}"


def _duration(seconds):
    return f"{seconds / 60:.0f} min" if seconds >= 120 else f"{max(seconds, 1):.0f} s"


def _megabytes(mb):
    return f"{mb / 1024:.1f} GB" if mb >= 1024 else f"{mb:.0f} MB"


# --- one object's bind ----------------------------------------------------------------------

class BindInput:
    """What binding one object needs, read on the main thread: the surface in the solve frame
    (world lengths, so that unapplied scale does not distort the tets), the settings, and the
    cage object's surface. build() then needs nothing of bpy."""

    def __init__(self, obj):
        common.single_user(obj)
        settings = obj.tetdeform
        self.name, self.mode = obj.name, settings.bind_mode
        self.quality, self.max_volume = settings.quality, settings.max_volume
        self.resolution, self.time_limit = settings.cage_resolution, settings.bind_time_limit
        self.V, self.F = helpers.object_surface(obj)
        if len(self.F) == 0:
            raise UserError(f"'{obj.name}' has no faces to bind")
        common.check_finite(obj, self.V, f"'{obj.name}'")
        self.fingerprint = helpers.fingerprint(self.V)
        self.frame = common.solve_frame(obj)
        self.cage = self._cage_surface(obj, settings) if self.mode == 'CAGE_OBJECT' else None
        self.seconds = self._estimated_seconds()
        self.phase = "starting"

    def _estimated_seconds(self):
        """What the status bar and the progress bar count on."""
        if self.mode == 'VOXEL_CAGE':
            return voxel_cage_seconds(len(self.V))
        # A Cage Object gets Steiner points on its surface: an estimate of the order only.
        V, F = (self.frame.points(self.V), self.F) if self.cage is None else self.cage[1:]
        return mesh_seconds(estimated_tets(len(F), self.quality, self.max_volume,
                                           box_share(V, F)))

    def _cage_surface(self, obj, settings):
        """(name, CV (#C, 3) in the solve frame, CF (#CF, 3)) of the cage object."""
        cage = settings.cage_object
        if cage is None:
            raise UserError("Choose the cage object, or set Bind to Voxel Cage")
        if cage == obj:
            raise UserError("The cage must be another object than the one it deforms")
        CV, CF = helpers.surface_in_space_of(obj, cage)
        common.check_finite(cage, CV, f"the cage '{cage.name}'")
        return cage.name, self.frame.points(CV), CF

    def build(self, cancel=None):
        """(object-space TetMesh, Embedding or None). Numpy and native only: runs on a worker
        thread; cancel (an api.CancelToken) stops TetGen."""
        W = self.frame.points(self.V)
        embedding = None
        if self.mode == 'TETRAHEDRALIZE':
            tet_mesh = self._tetrahedralize(W, cancel)
        else:
            if self.mode == 'VOXEL_CAGE':
                self.phase = "building the voxel cage"
                tet_mesh = api.cage(W, self.F, kind="voxel", resolution=self.resolution)
            else:
                tet_mesh = self._user_cage(cancel)
            self.phase = "embedding the mesh in the cage"
            embedding = api.embed(tet_mesh, W)
            self._check_outside(embedding)
        stored = self.frame.object_points(tet_mesh.vertices)
        if embedding is None:  # the surface vertices exactly as they are, not as a round trip
            stored[:len(self.V)] = self.V
        return api.TetMesh(stored, tet_mesh.tets, tet_mesh.num_surface_vertices), embedding

    def _mesher(self, run, what):
        """run() (a mesher call), its time limit said in terms of the Bind panel."""
        try:
            return run()
        except mesher.TimeLimitReached as error:
            raise UserError(f"TetGen did not finish {what} within {error.limit:g} s: raise "
                            "Time Limit in the Bind panel, or make fewer tets (a higher Quality, "
                            "Max Vol. 0, or a Voxel Cage)") from None

    def _tetrahedralize(self, W, cancel):
        self.phase = "checking the surface"
        report = api.check_surface(W, self.F)
        if not report.ok:
            # Merge by Distance leaves a second face on the same vertices: say what removes it.
            self._refuse_filling(report.message,
                                 _DELETE_DUPLICATE_FACES if report.duplicate_faces else "")
        self.phase = "filling it with tets"
        try:
            return self._mesher(lambda: api.tetrahedralize(
                W, self.F, quality=self.quality, max_relative_volume=self.max_volume,
                time_limit=self.time_limit, cancel=cancel), f"filling '{self.name}' with tets")
        except ValueError as error:  # e.g. loose vertices outside the surface
            loose = len(self.V) > len(np.unique(self.F))
            self._refuse_filling(error.reason.removeprefix("tetrahedralize: "),
                                 "Delete them: in Edit Mode, Mesh > Clean Up > Delete Loose"
                                 if loose else "")

    def _refuse_filling(self, problem, fix=""):
        cage = "bind it with a cage instead: set Bind to Voxel Cage or Cage Object"
        advice = f"{fix}; or {cage}" if fix else cage[:1].upper() + cage[1:]
        raise UserError(f"'{self.name}' cannot be filled with tets: {problem}. {advice}")

    def _user_cage(self, cancel):
        name, CV, CF = self.cage
        self.phase = "filling the cage with tets"
        try:
            return self._mesher(lambda: api.cage(
                CV, CF, kind="user", quality=self.quality, max_relative_volume=self.max_volume,
                time_limit=self.time_limit, cancel=cancel), f"filling the cage '{name}' with tets")
        except ValueError as error:
            raise UserError(f"The cage object '{name}' cannot be used: {error}") from None

    def _check_outside(self, embedding):
        outside, total = embedding.outside, embedding.num_points
        if outside > _MAX_OUTSIDE * total:
            raise UserError(f"The cage leaves {outside} of the {total} vertices of '{self.name}' "
                            "outside: make the cage enclose the whole mesh (scale it up), or use "
                            "Voxel Cage")


_DELETE_DUPLICATE_FACES = (
    "To delete them, in Edit Mode: Select > Select All by Trait > Non Manifold, Delete > Only "
    "Faces, then Select All by Trait > Non Manifold again and Face > Fill (Alt F)")


def _moved_controls(obj):
    """Names of the handle controls that are away from their rest pose."""
    moved = []
    for handle in obj.tetdeform.handles:
        if handle.control is None:
            continue
        try:
            still = np.allclose(helpers.handle_transform(obj, handle), np.eye(4), atol=1e-9)
        except KeyError:  # a missing bone: Solve says so
            continue
        if not still:
            moved.append(handle.control.name)
    return moved


def store(obj, bind_input, built):
    """Stores a built bind with obj (main thread); returns the (level, message) reports. The
    handles keep the rest poses of their controls: binding again does not lose their pose."""
    tet_mesh, embedding = built
    helpers.store_bind(obj, bind_input.mode, tet_mesh, embedding)
    reports = [('INFO', f"Bound '{obj.name}': {tet_mesh.num_tets} tets, "
                        f"{tet_mesh.num_vertices} tet vertices ({KIND_LABELS[bind_input.mode]})")]
    if embedding is not None and embedding.outside:
        reports.append(('WARNING', f"{embedding.outside} of the {embedding.num_points} vertices "
                                   f"of '{obj.name}' are outside the cage and follow it by "
                                   "extrapolation: a larger cage deforms them better"))
    moved = _moved_controls(obj)
    if moved:
        reports.append(('INFO', f"The handles keep their rest poses: {', '.join(moved)} stay "
                                "posed, and Solve deforms to that pose. Rest Pose (in the handle "
                                "list) makes a control's current pose its rest"))
    return reports


# --- several objects, one operator ----------------------------------------------------------

def _attempt(bind_input, cancel):
    """bind_input.build(), or the error that stopped it: one object's failure is reported with
    the others' results instead of ending the run."""
    try:
        return bind_input.build(cancel)
    except (UserError, ValueError, RuntimeError) as error:
        return error


class BindRun:
    """Binds objects (the active first) one after the other, each on a worker thread, for
    animation_io.ModalJobs. An object that cannot be bound is reported and the others go on:
    binds are independent, and each can take minutes, which stopping at the first failure
    would throw away (or leave undone). Nothing is stored before all are built, so Esc changes
    nothing; the run fails only when no object could be bound."""

    _STEPS = 100  # of the progress bar per object
    cancel_message = "Bind cancelled: nothing was bound"
    # TetGen says nothing while it runs: the status tells the seconds against the estimate
    # rather than a time left that would only restate the estimate.
    tells_time = True

    def __init__(self, objects):
        self._inputs, self._failures = [], []
        for obj in objects:
            try:
                self._inputs.append(BindInput(obj))
            except UserError as error:
                self._failures.append(str(error))
        if not self._inputs:
            raise UserError("\n".join(self._failures))
        self.total = self._STEPS * len(self._inputs)
        self._built = []
        self._started = 0.0

    @property
    def object_names(self):
        """The objects being bound, whose Bind panels show the status."""
        return [bind_input.name for bind_input in self._inputs]

    def _current(self):
        return self._inputs[min(len(self._built), len(self._inputs) - 1)]

    def next_job(self):
        if len(self._built) == len(self._inputs):
            return None
        bind_input = self._current()
        job = results.WorkerJob(lambda cancel: _attempt(bind_input, cancel),
                                "tetdeform bind")
        self._started = time.monotonic()
        job.start()
        return job

    def accept(self, outcome):
        self._built.append(outcome)

    def _elapsed(self):
        return time.monotonic() - self._started

    def progress(self):
        # The bar follows the estimate, short of the end.
        fraction = min(self._elapsed() / max(self._current().seconds, 1e-3), 0.95)
        return self._STEPS * (len(self._built) + fraction)

    def status(self):
        """"'Sphere' (1 of 2): filling it with tets, 12 s of about 24"."""
        current = self._current()
        where = f" ({len(self._built) + 1} of {len(self._inputs)})" if len(self._inputs) > 1 \
            else ""
        elapsed, expected = self._elapsed(), max(current.seconds, 1.0)
        time_so_far = (f"{elapsed:.0f} s of about {expected:.0f}" if elapsed <= expected else
                       f"{elapsed:.0f} s, more than the {expected:.0f} s expected")
        return f"'{current.name}'{where}: {current.phase}, {time_so_far}"

    def finish(self):
        """Stores every bind that was built; (level, message) reports of all the objects."""
        reports, failures = [], list(self._failures)
        for bind_input, outcome in zip(self._inputs, self._built):
            obj = bpy.data.objects.get(bind_input.name)
            if isinstance(outcome, Exception):
                failures.append(str(outcome))
            elif obj is None:
                failures.append(f"'{bind_input.name}' was deleted during Bind")
            elif helpers.fingerprint(helpers.vertex_positions(obj.data)) != \
                    bind_input.fingerprint:
                failures.append(f"'{obj.name}' was edited during Bind: bind it again")
            else:
                reports += store(obj, bind_input, outcome)
        if not reports:
            raise UserError("\n".join(failures))
        return [('ERROR', failure) for failure in failures] + reports

    def abort(self):
        """Nothing to put back: binds are stored only by finish()."""


class OBJECT_OT_tetdeform_bind(animation_io.ModalJobs, common.MeshOperator, Operator):
    """Fill the mesh with tets, or build a cage and embed the mesh in it; every selected mesh
    object, each with its own settings. Esc cancels"""
    bl_idname = "object.tetdeform_bind"
    bl_label = "Bind"
    bl_options = {'REGISTER', 'UNDO'}

    def make_run(self, context):
        objects = common.selected_meshes(context)
        active = objects[0]
        # A selected Cage Object of another is the cage it is deformed by, not a mesh to bind.
        cages = {o.tetdeform.cage_object for o in objects if o.tetdeform.bind_mode == 'CAGE_OBJECT'}
        with common.object_mode(context):  # Edit-mode changes reach the mesh only then
            return BindRun([o for o in objects if o == active or o not in cages])


def register():
    bpy.utils.register_class(OBJECT_OT_tetdeform_bind)


def unregister():
    bpy.utils.unregister_class(OBJECT_OT_tetdeform_bind)
