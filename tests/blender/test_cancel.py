"""A solve running in the worker thread (as the modal Solve operator runs it) keeps Blender's
Python responsive, stops when cancelled, and leaves the object as it was."""
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from support import check, common, gathering, positions, results, scene  # noqa: E402


def cancelled_job():
    scene.clear_scene()
    bar, _empty = scene.bar_scene(degrees=90)
    rest = positions(bar)
    job = results.SolveJob(gathering.gather(bar))
    job.start()
    spins = 0
    while job.iteration < 1 and not job.done:  # Python keeps running meanwhile: GIL released
        spins += 1
    job.cancel()
    result = job.outcome()
    check(spins > 100, f"the main thread ran {spins} loops during the solve")
    check(result.stats["status"] == "cancelled", f"the solve stopped ({result.stats['status']} "
                                                 f"after {result.stats['iterations']} iterations)")
    check(not result.ok and np.array_equal(result.positions, job.problem.start),
          "a cancelled result is the start shape")
    try:
        results.apply_result(bar, job.problem, result)
    except common.UserError as error:
        check("cancelled" in str(error), f"applying it is refused: {error}")
    else:
        raise AssertionError("a cancelled result was applied")
    check(bar.data.shape_keys is None and np.array_equal(positions(bar), rest),
          "no shape key was written and the mesh is unchanged")
    return bar


def finished_job(bar):
    job = results.SolveJob(gathering.gather(bar))
    job.start()
    while not job.done:
        time.sleep(0.01)
    results.apply_result(bar, job.problem, job.outcome())
    check("TetDeform" in bar.data.shape_keys.key_blocks, "an uncancelled job's result is applied")


finished_job(cancelled_job())
print("test_cancel: all passed")
