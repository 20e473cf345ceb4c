"""Live-editing benchmark, run headless by scripts/bench.sh:

    blender -b --factory-startup --python-exit-code 1 --python scripts/bench_live.py -- \
        --out bench/results/live.jsonl [--repeats 3]

The Empty of the demo bar (1 x 1 x 6, bottom anchored) sweeps a 90 degree bend in 60 steps, and
each step is one live.LiveSession.update (what the modal operator runs per tick: reading the
controls, the solve within the budget, the embedding apply and the key write). Cases:
  cage: the bar subdivided to ~106k vertices in a voxel cage of ~5k tets, with CG and with
        Cholesky (the linear-solver choice for small cages), shown through the smooth
        embedding, and once through the linear one (Smooth Surface off);
  mesh: the bar bound as a mesh of ~20k tets.
Per case (median over the repeats of each figure): update median, p95 and max in ms, solver
iterations, the updates that reached their targets within the budget, the updates and seconds
the settling took once the hand stopped, the settled shape's distance from a fresh Solve, and
the same sweep solved from scratch each step (gather + solve + write: pressing Solve). The
depsgraph evaluation after each move (Blender's, not the update's) is reported apart.
"""
import argparse
import json
import os
import resource
import statistics
import sys
import time

import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import demo_scene as scene  # noqa: E402

STEPS = 60
DEGREES = 90.0
GOALS_MS = {"cage": (33.0, 50.0), "mesh": (100.0, None)}  # median, p95


def dense_bar_scene(subdivisions, resolution):
    """The demo bar's surface subdivided (simple) `subdivisions` times, in a voxel cage."""
    scene.clear_scene()
    # (3, 3, 20) cells: 516 boundary triangles, 192 quads each at 4 levels: 99k vertices.
    bpy.ops.mesh.tetdeform_bar_add(cells=(3, 3, 20), size=scene.BAR_SIZE)
    bar = bpy.context.active_object
    modifier = bar.modifiers.new("Subdivide", 'SUBSURF')
    modifier.subdivision_type, modifier.levels = 'SIMPLE', subdivisions
    bpy.ops.object.modifier_apply(modifier=modifier.name)
    return _handles(bar, 'VOXEL_CAGE', cage_resolution=resolution)


def mesh_bar_scene(max_volume):
    scene.clear_scene()
    bpy.ops.mesh.tetdeform_bar_add(cells=scene.BAR_CELLS, size=scene.BAR_SIZE)
    return _handles(bpy.context.active_object, 'TETRAHEDRALIZE', quality=2.0,
                    max_volume=max_volume)


def _handles(bar, mode, **settings):
    co = np.empty(len(bar.data.vertices) * 3)
    bar.data.vertices.foreach_get("co", co)
    z = co[2::3]
    for name, members in (("Bottom", np.flatnonzero(z < 1e-4)),
                          ("Top", np.flatnonzero(z > scene.BAR_SIZE[2] - 1e-4))):
        bar.vertex_groups.new(name=name).add(members.tolist(), 1.0, 'REPLACE')
    scene.bind(bar, mode, **settings)
    bar.tetdeform.anchor_group = "Bottom"
    return bar, scene.add_handle(bar, "Top")


def _move(bar, empty, degrees):
    empty.matrix_world = scene.bar_bend_matrix(bar, degrees)
    start = time.perf_counter()
    bpy.context.view_layer.update()
    return time.perf_counter() - start


def sweep_once(bar, empty, live, linear):
    """One live sweep from rest; returns its figures."""
    _move(bar, empty, 0.0)
    session = live.LiveSession(bar, linear=linear)
    budget = bar.tetdeform_live.budget / 1e3
    seconds, solve, write, iterations, reached, depsgraph = [], [], [], [], 0, []
    for k in range(1, STEPS + 1):
        depsgraph.append(_move(bar, empty, DEGREES * k / STEPS))
        stats = session.update(budget)
        seconds.append(stats["seconds"])
        solve.append(stats["solve_seconds"])
        write.append(stats["write_seconds"])
        iterations.append(stats["iterations"])
        reached += stats["reached"]
        inverted = live.api.metrics(session.problem.mesh, session.session.positions)["inverted"]
        if inverted:
            raise AssertionError(f"update {k} inverted {inverted} tets")
    start, settle_updates = time.perf_counter(), 0
    while not session.settled:
        session.update(budget)
        settle_updates += 1
    settle_seconds = time.perf_counter() - start
    ms = 1e3 * np.array(seconds)
    return {"median_ms": float(np.median(ms)), "p95_ms": float(np.percentile(ms, 95)),
            "max_ms": float(ms.max()), "iterations_median": float(np.median(iterations)),
            "iterations_total": int(sum(iterations)), "reached_updates": int(reached),
            "settle_updates": settle_updates, "settle_seconds": settle_seconds,
            "solve_median_ms": 1e3 * float(np.median(solve)),
            "write_median_ms": 1e3 * float(np.median(write)),
            "depsgraph_median_ms": 1e3 * float(np.median(depsgraph)),
            "tet_vertices": session.problem.mesh.num_vertices,
            "linear_solver": session.session._last["linear_solver"]}, session


def scratch_once(bar, empty, addon, every):
    """Every `every`-th step of the sweep solved from scratch, as Solve would: gather, solve
    from rest, write the key. Returns the per-step seconds."""
    seconds = []
    for k in range(every, STEPS + 1, every):
        _move(bar, empty, DEGREES * k / STEPS)
        start = time.perf_counter()
        problem = addon.gathering.gather(bar)
        result = problem.solve()
        addon.helpers.write_shape_key(bar, "Scratch",
                                      addon.results.result_object_points(bar, result))
        seconds.append(time.perf_counter() - start)
    return seconds


def run_case(name, bar, empty, linear, repeats, addon):
    live, helpers = addon.live, addon.helpers
    _kind, tets, _count = helpers.bind_summary(bar)
    runs = []
    for _ in range(repeats):
        figures, session = sweep_once(bar, empty, live, linear)
        runs.append(figures)
    # The settled shape against a fresh solve of the final pose, in double precision.
    fresh = addon.gathering.gather(bar).solve()
    rest = session.problem.mesh.vertices
    difference = float(np.linalg.norm(session.session.points() - fresh.points, axis=1).max()
                       / np.linalg.norm(np.ptp(rest, axis=0)))
    scratch = 1e3 * np.array(scratch_once(bar, empty, addon, every=6))
    row = {"case": f"live_{name}", "tets": tets, "vertices": len(bar.data.vertices),
           "steps": STEPS, "degrees": DEGREES,
           "budget_ms": bar.tetdeform_live.budget, "repeats": repeats}
    for key in runs[0]:
        values = [run[key] for run in runs]
        row[key] = values[0] if isinstance(values[0], str) else statistics.median(values)
    goal_median, goal_p95 = GOALS_MS[name.split("_")[0]]
    row.update({
        "runs_median_ms": [round(run["median_ms"], 1) for run in runs],
        "settled_vs_solve": difference,
        "scratch_steps": len(scratch), "scratch_median_ms": float(np.median(scratch)),
        "scratch_p95_ms": float(np.percentile(scratch, 95)),
        "goal_median_ms": goal_median, "goal_p95_ms": goal_p95,
        "meets_goal": "yes" if row["median_ms"] <= goal_median and
                      (goal_p95 is None or row["p95_ms"] <= goal_p95) else "no",
        "blender": bpy.app.version_string,
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024})
    print(json.dumps(row), flush=True)
    return row


def main():
    parser = argparse.ArgumentParser(prog="bench_live.py")
    parser.add_argument("--out", default="bench/results/live.jsonl")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--subdivisions", type=int, default=4)
    parser.add_argument("--resolution", type=int, default=24)
    parser.add_argument("--max-volume", type=float, default=0.00005)
    parser.add_argument("--cases", default="cage,mesh")
    options = parser.parse_args(scene.script_args())
    addon = scene.enable_addon()
    rows = []
    cases = options.cases.split(",")
    if "cage" in cases:
        bar, empty = dense_bar_scene(options.subdivisions, options.resolution)
        for linear in ("auto", "cholesky", "cg"):
            rows.append(run_case(f"cage_{linear}", bar, empty, linear, options.repeats, addon))
        # What the smooth embedding (issue 27, on above) costs an update: the same without it.
        bar.tetdeform.smooth_surface = False
        rows.append(run_case("cage_auto_linear_embedding", bar, empty, "auto", options.repeats,
                             addon))
        bar.tetdeform.smooth_surface = True
    if "mesh" in cases:
        bar, empty = mesh_bar_scene(options.max_volume)
        rows.append(run_case("mesh_auto", bar, empty, "auto", options.repeats, addon))
    scene.append_rows(options.out, rows)


if __name__ == "__main__":
    main()
