"""How long Bind blocks Blender's main thread: the Bind button's operator (INVOKE_DEFAULT) on a
UV sphere in the real window under Xvfb. Two measures: the operator's own calls on the main
thread, each timed (the invoke call, for a Bind that is not modal the whole bind, and each
modal() call: its timer ticks and the last one, storing the bind); and a 10 ms timer of
Blender's own (bpy.app.timers), whose longest gap is the longest the window could not react at
all (Esc, navigation, redraws), whatever kept it.

    xvfb-run -a -s "-screen 0 1600x900x24" blender --factory-startup --enable-event-simulate \
        --python scripts/bench_bind_gui.py -- --out bench/results/bind.jsonl [--segments 400]

(BLENDER_USER_SCRIPTS with addons/tetdeform, as scripts/bench.sh sets it. The simulated Esc
closes the splash screen, which holds Blender's timers back while it is open, and the first 10 s
are left alone: the first redraws compile shaders, and turns of the event loop take seconds.)
Appends one row: the sphere, its tets, the seconds from the press to the stored bind, the
longest and the summed main-thread calls of the operator, the longest timer gap, and the time
from the operator's last return to the next tick (Blender's own undo step and redraw after a
finished operator). The --label (before, after) tells runs of two checkouts apart.
"""
import argparse
import os
import sys
import time
import traceback

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import demo_scene as scene  # noqa: E402

addon = scene.enable_addon()


def window_override():
    window = bpy.context.window_manager.windows[0]
    area = max((a for a in window.screen.areas if a.type == 'VIEW_3D'),
               key=lambda a: a.width * a.height)
    region = next(r for r in area.regions if r.type == 'WINDOW')
    return bpy.context.temp_override(window=window, area=area, region=region)


def steps(args):
    window = bpy.context.window_manager.windows[0]
    for value in ('PRESS', 'RELEASE'):  # closes the splash screen
        window.event_simulate(type='ESC', value=value, x=200, y=200)
    scene.clear_scene()
    bpy.ops.mesh.primitive_uv_sphere_add(segments=args.segments, ring_count=args.segments // 2)
    obj = bpy.context.active_object
    if hasattr(obj.tetdeform, "bind_time_limit"):  # not the mesher's limit: the machine's load
        obj.tetdeform.bind_time_limit = 900.0
    yield 10.0  # the first redraws compile the shaders (software GL: seconds per turn at first)
    blocks, ticks, ticking, ended, returned = [], [], [True], [], []
    operator = bpy.types.OBJECT_OT_tetdeform_bind
    modal = getattr(operator, "modal", None)
    if modal is not None:
        end = operator._end

        def noted_end(self, context):
            ended.append(True)
            return end(self, context)
        operator._end = noted_end

        def timed_modal(self, context, event):
            start = time.perf_counter()
            try:
                return modal(self, context, event)
            finally:
                blocks.append(time.perf_counter() - start)
                returned.append(time.monotonic())
        operator.modal = timed_modal

    def tick():
        ticks.append(time.monotonic())
        return 0.01 if ticking[0] else None
    bpy.app.timers.register(tick, first_interval=0.01)
    yield 0.5
    started = time.monotonic()
    with window_override():
        bpy.ops.object.tetdeform_bind('INVOKE_DEFAULT')
    blocks.append(time.monotonic() - started)
    while not addon.helpers.is_bound(obj):
        if ended or modal is None:
            raise RuntimeError("Bind ended without binding: see its report in the window")
        if time.monotonic() - started > 1000:
            raise RuntimeError("Bind did not end within 1000 s")
        yield 0.05
    seconds = time.monotonic() - started
    while not ticks or ticks[-1] < started + seconds:  # the tick ending the gap the bind was in
        yield 0.05
    ticking[0] = False
    # From the last tick before the press (or the press) to the first after the stored bind.
    during = [t for t in ticks if t <= started][-1:] or [started]
    during += [t for t in ticks if t > started]
    last = returned[-1] if returned else started + seconds  # Bind's last main-thread call
    row = {"case": "bind_gui_main_thread", "label": args.label, "segments": args.segments,
           "vertices": len(obj.data.vertices), "tets": addon.helpers.bind_summary(obj)[1],
           "seconds": round(seconds, 2), "main_thread_calls": len(blocks),
           "longest_block_ms": round(1000 * max(blocks), 1),
           "blocked_seconds": round(sum(blocks), 2),
           "longest_timer_gap_ms": round(1000 * max(b - a for a, b in zip(during, during[1:])),
                                         1),
           "after_return_ms": round(1000 * (min(t for t in during if t > last) - last), 1),
           "load_average": round(os.getloadavg()[0], 1)}
    print(row, flush=True)
    scene.append_rows(args.out, [row])


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--out", required=True)
    parser.add_argument("--segments", type=int, default=400)
    parser.add_argument("--label", default="")
    generator = steps(parser.parse_known_args(scene.script_args())[0])

    def run():
        try:
            return next(generator)
        except StopIteration:
            os._exit(0)
        except BaseException:
            traceback.print_exc()
            sys.stdout.flush()
            os._exit(1)
    bpy.app.timers.register(run, first_interval=1.0)


main()
