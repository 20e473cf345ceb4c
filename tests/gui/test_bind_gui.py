"""Bind in a real Blender window (Xvfb), as the button runs it: modal, the status bar saying
what it is doing and for how long, the window live meanwhile (this test's own timer goes on
running), Esc cancels it with nothing bound and no mesher left running; pressed again it binds
a dense sphere and a bar together, and one Ctrl+Z undoes both binds. (How long the main thread
is blocked: scripts/bench_bind_gui.py.)

Run by tests/gui/run.sh:  xvfb-run ... blender --factory-startup --enable-event-simulate
    --python tests/gui/test_bind_gui.py -- --repo R
"""
import os
import sys
import time

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import test_live_gui as gui  # noqa: E402  (the window helpers; its own steps run only as __main__)
from test_live_gui import check, press, scene, wait_until  # noqa: E402
import window_driver  # noqa: E402  (scripts/, on the path once test_live_gui is imported)

addon = gui.addon
helpers, binding = addon.helpers, addon.binding


def mesher_children():
    """Mesher processes that are children of this Blender."""
    me, found = os.getpid(), []
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            with open(f"/proc/{pid}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
            with open(f"/proc/{pid}/cmdline", "rb") as f:
                command = f.read()
        except OSError:
            continue
        if int(fields[1]) == me and fields[0] != "Z" and b"tetdeform_mesher" in command:
            found.append(int(pid))
    return found


def finished_binds():
    return sum(o.bl_idname == "OBJECT_OT_tetdeform_bind"
               for o in bpy.context.window_manager.operators)


def steps():
    print("gui: Bind of a dense sphere in a real window")
    _area, region = gui.view3d()
    press('ESC', *gui.centre(region))  # closes the splash screen, which takes every event
    yield 0.3
    scene.clear_scene()
    bpy.ops.mesh.tetdeform_bar_add(cells=(2, 2, 4), size=(1.0, 1.0, 2.0))
    bar = bpy.context.active_object
    bar.location = (4.0, 0.0, 0.0)
    # ~65k triangles: TetGen takes seconds (about 180k tets), time enough to press Esc.
    bpy.ops.mesh.primitive_uv_sphere_add(segments=256, ring_count=128)
    sphere = bpy.context.active_object
    sphere.tetdeform.bind_time_limit = 1800.0  # TetGen's seconds depend on the machine's load
    bar.select_set(True)
    bpy.ops.ed.undo_push(message="the scene, unbound")
    yield 0.3
    x, y = gui.centre(region)

    statuses = []
    status = binding.BindRun.status
    binding.BindRun.status = lambda run: statuses.append(status(run)) or statuses[-1]
    with gui.override():
        result = bpy.ops.object.tetdeform_bind('INVOKE_DEFAULT')
    check(result == {'RUNNING_MODAL'}, "Bind runs modally")
    yield from wait_until(lambda: statuses and "filling it with tets" in statuses[-1],
                          "the status to say TetGen is running")
    yield 0.5
    press('ESC', x, y)
    yield 0.5
    check(statuses[-1].startswith("'Sphere' (1 of 2): filling it with tets, "),
          f"the status bar said '{statuses[-1]}'")
    check(not helpers.is_bound(sphere) and not helpers.is_bound(bar), "Esc: nothing is bound")
    check(finished_binds() == 0, "the cancelled Bind did not finish")
    yield from wait_until(lambda: not mesher_children(), "the mesher to be gone", 5.0)
    check(True, "no mesher process is left running")

    print("gui: pressed again, it binds both selected objects; the window stays live")
    binding.BindRun.status = status
    started = time.monotonic()
    with gui.override():
        bpy.ops.object.tetdeform_bind('INVOKE_DEFAULT')
    turns = []  # this test's timer ticks while Bind runs: only if the window is not blocked
    yield from wait_until(lambda: turns.append(1) or finished_binds() == 1, "Bind to finish",
                          600.0)
    seconds = time.monotonic() - started
    check(helpers.is_bound(sphere) and helpers.is_bound(bar), "both are bound")
    check(len(turns) > 2, f"the window went on meanwhile: this test's timer ran {len(turns)} "
                          "times")
    print(f"  the sphere's {helpers.bind_summary(sphere)[1]} tets bound in {seconds:.1f} s")

    print("gui: one Ctrl+Z undoes the binds of both")
    press('Z', x, y, ctrl=True)
    yield 0.5
    objects = bpy.data.objects  # undo rebuilt them: look them up again
    check(not helpers.is_bound(objects["Sphere"]) and not helpers.is_bound(objects["Bar"]),
          "after one undo neither is bound")
    print("test_bind_gui: all passed")


window_driver.run(steps())
