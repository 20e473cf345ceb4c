"""A bake pressed in Blender's window against the same bake headless, run by
scripts/bench.sh bake (issue 19, item 6):

    blender -b --factory-startup --python scripts/bench_bake_gui.py -- --make F.blend --scene bar
    blender -b --factory-startup F.blend --python scripts/bench_bake_gui.py -- \
        --headless H.json [--repeats 3]
    xvfb-run -a -s "-screen 0 1600x900x24" blender --factory-startup \
        F.blend --python scripts/bench_bake_gui.py -- --window H.json \
        [--out bench/results/apps.jsonl] [--repeats 3]

--make writes the scene: `bar`, the demo bar bound as a mesh of 3240 tets, its top keyed on an
Empty bending it 120 degrees over 100 frames; `sphere`, the ~100k-vertex sphere of
bench_blender.py in a ~5k-tet voxel cage, swinging and turning over 100 frames (a heavy scene to
draw); both baked by Bake Handles; or `morph`, the demo's Morph Bar (3240 tets, a 150 degree
twist, the slider keyed over 48 frames) baked by Bake Morph. --headless bakes it with execute()
(as scripts and blender -b do) and writes the runs to H.json; --window bakes it in the real
window as the button does (invoke: modal, the viewport in view, the sidebar open) and with
execute() in the same window, alternately, each run once the viewport has finished drawing what
came before (its anti-aliasing passes), and appends one JSON row of medians with the headless
ones and the button/headless ratio to --out. The output is the panel's default (Auto: keys for
the bar and the morph, a point cache for the sphere).

The window runs without --enable-event-simulate, as an animator's Blender does: with it,
Blender's main loop never sleeps between events (so that simulated input comes without delay),
and its core polling X11 was measured taking 2.3 s of CPU during a 2.9 s Bake Morph, from the
solver. Opened with a .blend, Blender shows no splash screen, so no key press is needed."""
import argparse
import json
import os
import statistics
import sys
import time

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import bench_blender  # noqa: E402
import demo_scene as scene  # noqa: E402
import window_driver  # noqa: E402
from window_driver import override, view3d, window  # noqa: E402

FRAMES = 100
MORPH_FRAMES = 48
GOAL_RATIO = 1.3
# The viewport has finished drawing when it has not drawn for this long (seconds): after a
# change it draws once per anti-aliasing sample, back to back.
QUIET_SECONDS = 3.0


def bar_scene():
    """The demo bar bound as a mesh, its top keyed on every frame of a 120 degree bend."""
    scene.clear_scene()
    bar, empty = scene.bar_scene(degrees=0.0)
    scene.key_bend(bar, empty, list(range(1, FRAMES + 1)), degrees=120.0)
    bpy.context.scene.frame_start, bpy.context.scene.frame_end = 1, FRAMES
    return bar


def make(path, name):
    if name == "morph":
        scene.clear_scene()
        obj = scene.morph_scene(frames=(1, MORPH_FRAMES))[0]
        bpy.context.scene.frame_start, bpy.context.scene.frame_end = 1, MORPH_FRAMES
    else:
        obj = bar_scene() if name == "bar" else bench_blender.sphere_scene(400, 250, 8)
    obj["bench_scene"] = name
    scene.activate(obj)
    bpy.context.scene.frame_set(1)
    bpy.ops.wm.save_as_mainfile(filepath=path)


def baked_object():
    return next(o for o in bpy.data.objects if "bench_scene" in o)


def bake_operator(obj):
    """(the operator, its settings) of the scene: Bake Morph for the morph, else Bake Handles."""
    if obj["bench_scene"] == "morph":
        return bpy.ops.object.tetdeform_morph_bake, obj.tetdeform_morph_bake
    return bpy.ops.object.tetdeform_bake, obj.tetdeform_bake


def figures(obj, seconds):
    """One run's wall time and the bake's own figures."""
    settings = bake_operator(obj)[1]
    return {"seconds": seconds, "bake_seconds": settings.stat_seconds,
            "read_seconds": settings.stat_read_seconds,
            "solve_seconds": settings.stat_solve_seconds,
            "write_seconds": settings.stat_write_seconds,
            "iterations": settings.stat_iterations, "inverted": settings.stat_inverted,
            "frames": settings.stat_frames, "output": settings.stat_output}


def bake_now(obj, context_override=None):
    """A synchronous bake (execute), timed."""
    scene.activate(obj)
    operator = bake_operator(obj)[0]
    start = time.perf_counter()
    if context_override is None:
        operator()
    else:
        with context_override():
            operator()
    return figures(obj, time.perf_counter() - start)


def medians(runs, prefix):
    keys = [k for k in runs[0] if isinstance(runs[0][k], (int, float))]
    row = {f"{prefix}{k}": statistics.median(run[k] for run in runs) for k in keys}
    row[f"{prefix}runs_seconds"] = [round(run["seconds"], 3) for run in runs]
    return row


def headless(path, repeats):
    obj = baked_object()
    runs = [bake_now(obj) for _ in range(repeats)]
    with open(path, "w") as f:
        json.dump({"runs": runs, "load": os.getloadavg()[0]}, f)
    print(f"bench_bake_gui: headless {[round(r['seconds'], 2) for r in runs]} s")


_drawn = {"at": time.monotonic()}


def _record_draw():
    _drawn["at"] = time.monotonic()


def quiet_viewport():
    """Has the viewport drawn, then waits until it has drawn everything a change asked for (at
    most a minute each)."""
    start = time.monotonic()
    view3d()[0].tag_redraw()
    while _drawn["at"] < start and time.monotonic() - start < 60:
        yield 0.2
    start = time.monotonic()
    while time.monotonic() - _drawn["at"] < QUIET_SECONDS and time.monotonic() - start < 60:
        yield 0.2


def window_steps(options):
    bpy.types.SpaceView3D.draw_handler_add(_record_draw, (), 'WINDOW', 'POST_PIXEL')
    yield 0.5
    obj = baked_object()
    scene.activate(obj)
    area, region = view3d()
    area.spaces.active.show_region_ui = True
    with override():
        bpy.ops.view3d.view_all(center=False)
    load = os.getloadavg()[0]
    addon = scene.enable_addon()
    operator, settings = bake_operator(obj)
    button, synchronous = [], []
    for _ in range(options.repeats):  # alternating, so that both see the same load
        yield from quiet_viewport()
        settings.has_stats = False
        start = time.perf_counter()
        with override():
            result = operator('INVOKE_DEFAULT')
        if result != {'RUNNING_MODAL'}:
            raise RuntimeError(f"the button bake did not run modally: {result}")
        while not settings.has_stats:
            if obj.name not in addon.animation_io.RUNNING:  # ended, and wrote no figures
                raise RuntimeError("the button bake failed: see its report above")
            yield 0.02
        button.append(figures(obj, time.perf_counter() - start))
        yield from quiet_viewport()
        synchronous.append(bake_now(obj, override))
        print(f"bench_bake_gui: button {button[-1]['seconds']:.2f} s, execute() in the window "
              f"{synchronous[-1]['seconds']:.2f} s")
    with open(options.window) as f:
        reference = json.load(f)
    kind, tets, vertices = addon.helpers.bind_summary(obj)
    row = {"case": "blender_bake_button", "scene": obj["bench_scene"],
           "operator": operator.idname_py(), "frames": button[0]["frames"],
           "tets": tets, "vertices": vertices, "bind": kind.lower(),
           "output": button[0]["output"], "repeats": options.repeats,
           **medians(reference["runs"], "headless_"), **medians(button, "button_"),
           **medians(synchronous, "window_execute_")}
    row["ratio"] = row["button_seconds"] / row["headless_seconds"]
    row["ratio_to_window_execute"] = row["button_seconds"] / row["window_execute_seconds"]
    row.update({"target_ratio": GOAL_RATIO,
                "meets_target": "yes" if row["ratio"] <= GOAL_RATIO else "no",
                "load": [round(reference["load"], 1), round(load, 1),
                         round(os.getloadavg()[0], 1)],
                "window": f"{window().width}x{window().height}",
                "event_simulate": bpy.app.use_event_simulate,
                "blender": bpy.app.version_string})
    print(json.dumps(row))
    scene.append_rows(options.out, [row])


def main():
    parser = argparse.ArgumentParser(prog="bench_bake_gui.py")
    parser.add_argument("--make", help="write the scene to this .blend")
    parser.add_argument("--scene", choices=("bar", "sphere", "morph"), default="bar")
    parser.add_argument("--headless", help="bake the open file with execute(); runs to this")
    parser.add_argument("--window", help="bake in the window; the headless runs are in this")
    parser.add_argument("--out", default="bench/results/apps.jsonl")
    parser.add_argument("--repeats", type=int, default=3)
    options = parser.parse_args(scene.script_args())
    scene.enable_addon()
    if options.make:
        make(os.path.abspath(options.make), options.scene)
    elif options.headless:
        headless(options.headless, options.repeats)
    elif options.window:
        window_driver.run(window_steps(options))
    else:
        parser.error("give --make, --headless or --window")


if __name__ == "__main__":
    main()
