"""Volume under stretch (issue 19, item 10), run headless by scripts/bench.sh:

    blender -b --factory-startup --python-exit-code 1 --python scripts/bench_volume.py -- \
        --out bench/results/volume.jsonl [--repeats 5]

The demo bar (1 x 1 x 6, 4 x 4 x 24 cells bound as a mesh, bottom anchored: the demo's bind and
one ten times finer) with its top's Empty pulled 25% of its length along the bar, solved with
Volume Stiffness 0 (the paper's LSD, the panel's default before issue 19), 4 and 10 (the
panel's default since): the volume ratio, stretch, iterations and the solver's and the Solve
operator's time (medians of the repeats); the same for the demo's 90 degree bend, the edit the
volume term costs most iterations on. The pull is also dragged in Live (30 updates of a 25 ms
budget along the way, and 3): the key's volume ratio right after the drag and once Live has
settled. One JSON line per bind, case and stiffness is appended to --out.
"""
import argparse
import json
import os
import statistics
import sys
import time

import bpy
from mathutils import Matrix

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import demo_scene as scene  # noqa: E402

PULL = 0.25
STIFFNESSES = (0.0, 4.0, 10.0)
DRAG_STEPS = (30, 3)  # a slow drag, a quick one
MAX_VOLUMES = (0.0005, 0.00005)  # the demo's bind (3.2k tets) and a denser one (~20k)


def pull_matrix(bar, rest, fraction):
    """The top Empty's rest matrix moved `fraction` of the bar's length along the bar."""
    return Matrix.Translation((0.0, 0.0, fraction * scene.BAR_SIZE[2])) @ rest


def solved(bar, repeats):
    """Per stiffness, the Solve operator's figures with its time and the solver's (medians of the
    repeats, the stiffnesses taking turns so that a change of load hits them alike)."""
    times = {stiffness: ([], []) for stiffness in STIFFNESSES}
    stats = {}
    for _ in range(repeats):
        for stiffness in STIFFNESSES:
            start = time.perf_counter()
            scene.solve(bar, volume_stiffness=stiffness)
            operator, solver = times[stiffness]
            operator.append(time.perf_counter() - start)
            solver.append(bar.tetdeform.stat_seconds)
            stats[stiffness] = scene.stats_dict(bar)
            assert stats[stiffness]["status"] == "converged" and stats[stiffness]["inverted"] == 0
    for stiffness, (operator, solver) in times.items():
        stats[stiffness]["seconds"] = statistics.median(solver)
        stats[stiffness]["operator_seconds"] = statistics.median(operator)
    return stats


def live_drag(bar, empty, rest, stiffness, steps):
    """Live's key right after the pull is dragged in `steps` updates, and once settled."""
    live = sys.modules["tetdeform.live"]
    api = sys.modules["tetdeform.api"]
    bar.tetdeform.volume_stiffness = stiffness
    empty.matrix_world = rest
    bpy.context.view_layer.update()
    session = live.LiveSession(bar)
    seconds = []
    for k in range(1, steps + 1):
        empty.matrix_world = pull_matrix(bar, rest, PULL * k / steps)
        bpy.context.view_layer.update()
        seconds.append(session.update(0.025)["seconds"])
    mesh = session.problem.mesh
    dragged = api.metrics(mesh, session.session.positions)
    updates = 0
    while not session.settled and updates < 500:
        session.update(0.025)
        updates += 1
    settled = api.metrics(mesh, session.session.positions)
    assert dragged["inverted"] == 0 and settled["inverted"] == 0
    return {f"live_{steps}_dragged": dragged["volume_ratio"],
            f"live_{steps}_settled": settled["volume_ratio"],
            f"live_{steps}_settle_updates": updates,
            f"live_{steps}_update_ms": 1e3 * statistics.median(seconds)}


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--out", default=None)
    parser.add_argument("--repeats", type=int, default=5)
    options = parser.parse_args(scene.script_args())
    addon = scene.enable_addon()
    rows = []
    for max_volume in MAX_VOLUMES:
        scene.clear_scene()
        bar, empty = scene.bar_scene(degrees=0.0)
        scene.bind(bar, 'TETRAHEDRALIZE', quality=2.0, max_volume=max_volume)
        rest = empty.matrix_world.copy()
        tets = addon.stored_bind.load_current_bind(bar)[0].num_tets
        for case, matrix in (("pull_25", pull_matrix(bar, rest, PULL)),
                             ("bend_90", scene.bar_bend_matrix(bar, 90.0))):
            empty.matrix_world = matrix
            for stiffness, stats in solved(bar, options.repeats).items():
                row = {"case": case, "tets": tets, "volume_stiffness": stiffness, **stats}
                if case == "pull_25":
                    for steps in DRAG_STEPS:
                        row.update(live_drag(bar, empty, rest, stiffness, steps))
                    empty.matrix_world = matrix
                rows.append(row)
                print(json.dumps(row))
    if options.out:
        scene.append_rows(options.out, rows)


main()
