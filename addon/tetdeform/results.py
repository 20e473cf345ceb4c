# SPDX-License-Identifier: GPL-3.0-or-later
"""Writing a result: refusing one short of its targets, the result shape key, the heat map and
the figures; and the worker-thread jobs (WorkerJob, and SolveJob, a problem solved on one)."""
import threading

import numpy as np

from . import api, example_poses, helpers
from .common import UserError


# A result past these is reported as far outside normal distortion (a typo'd control, say).
VOLUME_RATIO_LIMITS = (0.5, 2.0)
STRETCH_LIMIT = 2.0
# On the Key datablock (it goes with the mesh and its keys, a library override's own mesh
# included): {name: fingerprint of the positions} of each result key the add-on wrote.
WRITTEN_KEYS = "_tetdeform_written"


def check_result(result):
    """Refuses a result that is not the deformation asked for, saying what stopped it."""
    stats, options = result.stats, result.problem.options
    status = stats["status"]
    short = (f"the handles stopped {stats['handle_error']:.3g} from their targets after "
             f"{stats['iterations']} iterations")
    if status == "cancelled":
        raise UserError("The solve was cancelled; the mesh is unchanged")
    if status == "unreachable":
        # A cage bind's tets are the cage's: more of them is a finer cage.
        finer = ("bind with a finer cage (raise Resolution for a Voxel Cage)"
                 if result.problem.embedding is not None else "bind with more tets")
        raise UserError(f"Unreachable target: {stats['message']} ({short}). Move the controls "
                        f"less far, anchor fewer vertices or {finer}; the mesh is unchanged")
    if result.ok:
        return
    if status == "time_limit":
        raise UserError(f"Stopped by the Time Limit ({options.time_limit_seconds:g} s) before "
                        f"the handles got there: {short}. Raise Time Limit under Advanced (0: no "
                        "limit); the mesh is unchanged")
    if status == "iteration_limit":
        raise UserError(f"Stopped by Max Iterations ({options.max_iterations}) before the "
                        f"handles got there: {short}. Raise Max Iterations under Advanced; the "
                        "mesh is unchanged")
    raise UserError(f"The solve ended '{status}' short of the targets: {short}; the mesh is "
                    "unchanged")


def result_warning(stats):
    """A sentence when an accepted result is far outside normal distortion, else ''."""
    problems = []
    if stats["inverted"]:
        problems.append(f"{stats['inverted']} inverted tets")
    low, high = VOLUME_RATIO_LIMITS
    if not low <= stats["volume_ratio"] <= high:
        problems.append(f"volume ratio {stats['volume_ratio']:.3g}")
    if stats["stretch"] > STRETCH_LIMIT:
        problems.append(f"stretch {stats['stretch']:.3g}")
    if stats["status"] != "converged":
        problems.append(f"not converged ({stats['status'].replace('_', ' ')})")
    return ("Check the result: " + ", ".join(problems)) if problems else ""


def store_stats(settings, stats):
    """Keeps a solve's figures (stats of a DeformResult) for the Last Solve panel."""
    settings.has_stats = True
    settings.stat_status = stats["status"]
    settings.stat_iterations = stats["iterations"]
    settings.stat_seconds = stats["seconds"]
    settings.stat_volume_ratio = stats["volume_ratio"]
    settings.stat_stretch = stats["stretch"]
    settings.stat_min_det = stats["min_det"]
    settings.stat_inverted = stats["inverted"]
    settings.stat_handle_error = stats["handle_error"]
    settings.stat_warning = result_warning(stats)


def key_points(problem, points):
    """(#V, 3) object-space shape-key positions of the object's vertices from their points
    (#V, 3) solved in the solve frame: under Armature modifiers (problem.skin) the corrective
    that they show as those points."""
    positions = problem.solve_frame.object_points(points)
    return positions if problem.skin is None else problem.skin.invert(positions)


def result_object_points(obj, result):
    """(#V, 3) object-space positions of obj's vertices in an accepted result: what a shape key
    holds."""
    return key_points(result.problem, result.points[:len(obj.data.vertices)])


def record_result_key(obj):
    """Records obj's result key as it is now as what the add-on wrote there (is_written);
    nothing without one."""
    keys = obj.data.shape_keys
    name = obj.tetdeform.result_shape_key
    if keys is None or name not in keys.key_blocks:
        return
    if WRITTEN_KEYS not in keys:
        keys[WRITTEN_KEYS] = {}
    keys[WRITTEN_KEYS][name] = helpers.fingerprint(
        helpers.shape_key_positions(keys.key_blocks[name]), np.float32)


def write_result_key(obj, positions):
    """Writes positions (#V, 3, object space) as obj's result key and records them as the
    add-on's."""
    helpers.write_shape_key(obj, obj.tetdeform.result_shape_key, positions)
    record_result_key(obj)


def is_written(obj, key):
    """True when shape key `key` of obj holds what the add-on last wrote under its name: a key
    made or edited by hand (a sculpt) is not. A Key without the record, from an add-on that
    kept none, counts as written when the settings hold a solve's figures (has_stats) and the
    key has the Result Key name: what that add-on wrote there."""
    written = obj.data.shape_keys.get(WRITTEN_KEYS)
    if written is None:
        return obj.tetdeform.has_stats and key.name == obj.tetdeform.result_shape_key
    return written.get(key.name) == helpers.fingerprint(helpers.shape_key_positions(key),
                                                        np.float32)


def apply_result(obj, problem, result):
    """Writes an accepted result as the result shape key (and heat map), and its figures;
    returns the warning sentence of result_warning ('' for a normal result)."""
    check_result(result)
    settings = obj.tetdeform
    count = len(obj.data.vertices)
    write_result_key(obj, result_object_points(obj, result))
    if settings.handle_shape_key:  # the result already contains the key's motion: show it once
        obj.data.shape_keys.key_blocks[settings.handle_shape_key].value = 0.0
    if settings.use_heat_map:
        distortion = api.vertex_distortion(problem.mesh, result.tet_energy, problem.metric,
                                           problem.embedding)
        helpers.write_heat_map(obj.data, distortion[:count])
    store_stats(settings, result.stats)
    example_poses.store_weights(obj, result)
    return settings.stat_warning


class WorkerJob:
    """work(cancel) run on a worker thread, cancel being an api.CancelToken. Nothing of bpy is
    touched there: what it needs is read before and its outcome applied after, on Blender's main
    thread. start, done, cancel and outcome are what animation_io.ModalJobs drives."""

    def __init__(self, work, name):
        self.iteration = 0
        self._work = work
        self._cancel = api.CancelToken()
        self._result = None
        self._error = None
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)

    def start(self):
        self._thread.start()

    def _run(self):
        try:
            self._result = self._work(self._cancel)
        except Exception as error:  # handed to the main thread by outcome()
            self._error = error

    @property
    def done(self):
        return not self._thread.is_alive()

    def cancel(self):
        """Stops the work at its next check of the token and waits for the thread."""
        self._cancel.cancel()
        self._thread.join()

    def outcome(self):
        """What work returned, once the thread has ended; raises what it raised."""
        self._thread.join()
        if self._error is not None:
            raise self._error
        return self._result


class SolveJob(WorkerJob):
    """A Deformation solved on a worker thread (its DeformResult is the outcome), or anything
    with its solve(progress, cancel), such as a bake's frames."""

    def __init__(self, problem):
        super().__init__(lambda cancel: problem.solve(progress=self._progress, cancel=cancel),
                         "tetdeform solve")
        self.problem = problem

    def _progress(self, iteration, _energy):
        self.iteration = iteration
        return True
