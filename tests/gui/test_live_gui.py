"""Live editing and Solve in a real Blender window (Xvfb), driven by simulated input as a user
would: Ctrl+Alt+L starts Live, G and mouse moves drag the handle Empty (the key must follow
during the drag), R turns it, Esc leaves Live (one finished operator, the settled shape equal to
a fresh solve); the Solve operator runs modally and Esc cancels it with the mesh unchanged;
Bake Morph runs modally, counting the frames in the status bar, and Esc cancels it; Ctrl+Z after
Live lands on a settled shape (Live on or off); Bake Handles
on two selected bars says frame N of M and the time left, is one undo step, and bakes what the
synchronous bake does. Writes the README screenshots into the folder given by --shots.

Run by tests/gui/run.sh:  xvfb-run ... blender --factory-startup --enable-event-simulate
    --python tests/gui/test_live_gui.py -- --repo R [--shots DIR]
"""
import argparse
import os
import re
import sys
import time

import bpy
import numpy as np

_ARGS = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
_parser = argparse.ArgumentParser()
_parser.add_argument("--repo", required=True)
_parser.add_argument("--shots", default="")
OPTIONS = _parser.parse_known_args(_ARGS)[0]
sys.path.insert(0, os.path.join(OPTIONS.repo, "tests", "blender"))
import support  # noqa: E402  (enables the add-on; scripts/ on the path)
from support import check, positions, scene  # noqa: E402
import window_driver  # noqa: E402
from window_driver import override, press, view3d, window  # noqa: E402

addon = support.addon
live = addon.live


def centre(region, dx=0, dy=0):
    return region.x + region.width // 2 + dx, region.y + region.height // 2 + dy


def move(x, y):
    window().event_simulate(type='MOUSEMOVE', value='NOTHING', x=x, y=y)


def screenshot(name):
    if not OPTIONS.shots:
        return
    os.makedirs(OPTIONS.shots, exist_ok=True)
    path = os.path.join(OPTIONS.shots, name)
    with bpy.context.temp_override(window=window()):
        bpy.ops.screen.screenshot(filepath=path)
    print(f"  screenshot {path}")


# The sidebar draws one tab at a time: the TetDeform panel's draw() says when it is shown.
_drawn = {"at": 0.0}
_panel_draw = addon.ui.VIEW3D_PT_tetdeform.draw


def _recording_draw(self, context):
    _drawn["at"] = time.monotonic()
    _panel_draw(self, context)


addon.ui.VIEW3D_PT_tetdeform.draw = _recording_draw


def show_tetdeform_tab():
    """Opens the sidebar and cycles its tabs (Ctrl+wheel over the tabs) to TetDeform."""
    area, _region = view3d()
    area.spaces.active.show_region_ui = True
    yield 0.3
    sidebar = next(r for r in area.regions if r.type == 'UI')
    # Over the tab strip at the region's edge: Ctrl+wheel over a field would change its value.
    x, y = sidebar.x + sidebar.width - 8, sidebar.y + sidebar.height - 120
    for _ in range(8):
        asked = time.monotonic()
        area.tag_redraw()
        yield 0.3
        if _drawn["at"] > asked:
            return
        move(x, y)
        window().event_simulate(type='WHEELDOWNMOUSE', value='PRESS', x=x, y=y, ctrl=True)
    raise AssertionError("the TetDeform tab did not show in the sidebar")


def wait_until(condition, what, timeout=60.0):
    start = time.monotonic()
    while not condition():
        if time.monotonic() - start > timeout:
            raise AssertionError(f"timed out waiting for {what}")
        yield 0.05


def grab(x, y, pause):
    """G over (x, y), then 20 mouse moves to (x + 240, y + 80), `pause` seconds apart."""
    move(x, y)
    yield 0.1
    press('G', x, y)
    yield 0.2
    for i in range(1, 21):
        move(x + 12 * i, y + 4 * i)
        yield pause


def live_session():
    return live._RUNNING.get("Bar")._live if "Bar" in live._RUNNING else None


def steps():
    print("gui: a bar with a handle Empty, in a real window")
    _area, region = view3d()
    press('ESC', *centre(region))  # closes the splash screen, which takes every event
    yield 0.3
    scene.clear_scene()
    bar, empty = scene.bar_scene(degrees=0.0)
    bar.tetdeform.use_heat_map = True
    rest = positions(bar)
    area, region = view3d()
    space = area.spaces.active
    space.shading.type = 'SOLID'
    space.shading.color_type = 'VERTEX'
    space.overlay.show_extras = True
    scene.activate(bar)
    with override():
        bpy.ops.view3d.view_all(center=False)
    yield 0.5
    yield from show_tetdeform_tab()

    print("gui: Ctrl+Alt+L starts Live")
    x, y = centre(region)
    move(x, y)
    press('L', x, y, ctrl=True, alt=True)
    yield from wait_until(lambda: live_session() is not None, "Live to start")
    check(True, "Live is running")

    print("gui: select the Empty, G and mouse moves drag it; the key follows during the drag")
    scene.activate(empty)
    start_location = empty.matrix_world.translation.copy()
    yield 0.2
    yield from grab(x, y, 0.05)
    yield 0.5
    moved = (empty.matrix_world.translation - start_location).length
    check(moved > 0.1, f"the Empty moved {moved:.3f} during the drag")
    key = positions(bar, "TetDeform")
    top = support.helpers.vertex_group_members(bar, "Top")
    check(np.abs(key[top] - rest[top]).max() > 0.1,
          "the key's top followed before the drag was confirmed")
    press('LEFTMOUSE', x + 240, y + 80)
    yield 0.3

    print("gui: R turns the Empty; the shape settles on the handle")
    press('R', x + 240, y + 80)
    yield 0.2
    for i in range(1, 16):
        move(x + 240 - 6 * i, y + 80 + 10 * i)
        yield 0.05
    press('LEFTMOUSE', x + 150, y + 230)
    yield from wait_until(lambda: live_session() is not None and live_session().settled,
                          "Live to settle")
    members, expected = support.expected_handle_positions(bar, 0, rest)
    key = positions(bar, "TetDeform")
    check(np.abs(key[members] - expected).max() < 1e-4, "the settled key meets the Empty")
    check(bar.tetdeform_live.stat_state == "settled", "the panel says settled")
    check(bar.tetdeform.stat_inverted == 0, "0 inverted tets")
    check(addon.helpers.HEAT_MAP_ATTRIBUTE in bar.data.color_attributes,
          "the distortion colours are written")
    scene.activate(bar)
    yield 0.5
    screenshot("live.png")
    scene.activate(empty)

    print("gui: playback of the keyed Empty (Space) drives Live too")
    scene.key_bend(bar, empty, [1, 40], degrees=60.0)
    bpy.context.scene.frame_set(1)

    def on_the_empty():
        members, expected = support.expected_handle_positions(bar, 0, rest)
        return (live_session().settled
                and np.abs(positions(bar, "TetDeform")[members] - expected).max() < 1e-4)
    # settled alone may still be the pose before the frame change, which Live has not seen yet
    yield from wait_until(on_the_empty, "Live to settle on the Empty at frame 1")
    at_rest = positions(bar, "TetDeform").copy()
    press('SPACE', x, y)
    # Each frame played is a viewport redraw and a Live update on the main thread, over a second
    # with Xvfb's software GL on a loaded machine (playback plays every frame): wait for the key
    # to follow the frames however slowly they come, not for a frame number.
    yield from wait_until(lambda: np.abs(positions(bar, "TetDeform")[top]
                                         - at_rest[top]).max() > 0.1,
                          "the key to follow the playback", 180.0)
    check(bpy.context.scene.frame_current > 1,
          f"the key moved with the playback (frame {bpy.context.scene.frame_current})")
    press('SPACE', x, y)
    yield from wait_until(lambda: not bpy.context.screen.is_animation_playing, "playback to stop")
    yield from wait_until(on_the_empty, "Live to settle on the Empty after playback")
    print(f"  ok, settled on the Empty's pose at frame {bpy.context.scene.frame_current}")

    print("gui: Esc leaves Live; the result stays, one finished operator")
    press('ESC', x, y)
    yield from wait_until(lambda: live_session() is None, "Live to end")
    yield 0.2
    last = bpy.context.window_manager.operators[-1].bl_idname
    check(last == "OBJECT_OT_tetdeform_live", f"the last registered operator is {last}")
    fresh = addon.gathering.gather(bar).solve()
    solved = addon.results.result_object_points(bar, fresh)
    diagonal = np.linalg.norm(np.ptp(rest, axis=0))
    difference = np.abs(positions(bar, "TetDeform") - solved).max() / diagonal
    check(difference <= 1e-6, f"the key equals a fresh solve ({difference:.2e} of the diagonal)")
    check(np.array_equal(positions(bar, "Basis"), rest), "Basis untouched")
    scene.activate(bar)  # the sidebar went to another tab while the Empty was active
    yield from show_tetdeform_tab()
    screenshot("panel.png")

    print("gui: the shortcut toggles Live: on, then off again")
    press('L', x, y, ctrl=True, alt=True)
    yield from wait_until(lambda: live_session() is not None, "Live to start again")
    press('L', x, y, ctrl=True, alt=True)
    yield from wait_until(lambda: live_session() is None, "Live to stop on the second press")
    check(bar.tetdeform_live.stat_state == "left", "the second press left Live")

    empty_name = empty.name
    yield from undo_after_live(empty_name, rest, x, y)
    bar, empty = bpy.data.objects["Bar"], bpy.data.objects[empty_name]  # undo replaced them

    print("gui: the Solve operator runs modally with a progress bar, Esc cancels it")
    scene.bind(bar, 'TETRAHEDRALIZE', quality=2.0, max_volume=0.00002)
    empty.matrix_world = scene.bar_bend_matrix(bar, 150.0)
    bpy.context.view_layer.update()
    before = positions(bar, "TetDeform").copy()
    with override():
        result = bpy.ops.object.tetdeform_solve('INVOKE_DEFAULT')
    check(result == {'RUNNING_MODAL'}, "Solve runs modally")
    yield 0.3
    screenshot("solve_progress.png")
    press('ESC', x, y)
    yield 0.5
    check(np.array_equal(positions(bar, "TetDeform"), before), "the cancelled solve changed "
                                                                "nothing")
    last = bpy.context.window_manager.operators[-1].bl_idname
    check(last != "OBJECT_OT_tetdeform_solve", f"Solve did not finish (last operator {last})")
    yield from bake_morph(bar, x, y)
    yield from bake_handles()
    print("test_live_gui: all passed")


def undo_after_live(empty_name, rest, x, y):
    """Issue 26, item 10: G confirmed during Live pushes an undo step before the key catches up;
    G cancelled by Esc, Esc leaving Live, then Ctrl+Z landed there: the key 0.096 from the
    Empty (0.232 on a character). Every step undone to shows the settled shape, Live on or off."""
    print("gui: G, then G cancelled by Esc, Esc leaving Live, Ctrl+Z: the key meets the Empty")

    def gap():
        members, expected = support.expected_handle_positions(bpy.data.objects["Bar"], 0, rest)
        return np.abs(positions(bpy.data.objects["Bar"], "TetDeform")[members] - expected).max()

    scene.activate(bpy.data.objects["Bar"])
    press('L', x, y, ctrl=True, alt=True)
    yield from wait_until(lambda: live_session() is not None, "Live to start")
    scene.activate(bpy.data.objects[empty_name])
    start = bpy.data.objects[empty_name].matrix_world.translation.copy()
    yield 0.2
    yield from grab(x, y, 0.03)
    press('LEFTMOUSE', x + 240, y + 80)  # pushes its undo step with the key still following
    yield from wait_until(lambda: live_session().settled, "Live to settle")
    confirmed = bpy.data.objects[empty_name].matrix_world.translation.copy()
    press('G', x + 240, y + 80)
    yield 0.2
    for i in range(1, 11):
        move(x + 240 + 10 * i, y + 80)
        yield 0.03
    press('ESC', x + 340, y + 80)  # cancels the move, Live goes on
    yield from wait_until(lambda: live_session().settled, "Live to settle after the Esc")
    press('ESC', x, y)
    yield from wait_until(lambda: live_session() is None, "Live to end")
    with override():
        bpy.ops.ed.undo()
    yield 0.5
    empty = bpy.data.objects[empty_name]
    check((empty.matrix_world.translation - confirmed).length < 1e-6
          and (confirmed - start).length > 0.1, "Ctrl+Z went back to the confirmed G's step")
    check(gap() < 1e-4, f"with Live off the key meets the Empty there ({gap():.1e})")
    check(bpy.data.objects["Bar"].tetdeform.stat_inverted == 0, "0 inverted tets")
    print("gui: the same step undone to while Live runs: Live writes the settled key again")
    with override():
        bpy.ops.ed.redo()  # Live's own step
    yield 0.5
    scene.activate(bpy.data.objects["Bar"])
    press('L', x, y, ctrl=True, alt=True)
    yield from wait_until(lambda: live_session() is not None and live_session().settled,
                          "Live to start")
    with override():
        bpy.ops.ed.undo()  # the Empty where Live has it, the key as the G's step holds it
    yield from wait_until(lambda: gap() < 1e-4 and live_session().settled,
                          "the key to meet the Empty with Live on")
    check(True, f"with Live on the key meets the Empty ({gap():.1e})")
    scene.activate(bpy.data.objects["Bar"])  # the step undone to had the Empty active
    press('L', x, y, ctrl=True, alt=True)
    yield from wait_until(lambda: live_session() is None, "Live to stop")


def finished_bakes():
    return sum(o.bl_idname == "OBJECT_OT_tetdeform_morph_bake"
               for o in bpy.context.window_manager.operators)


def bake_morph(bar, x, y):
    """Bake Morph pressed like the button: modal, the status bar following the frames; Esc
    cancels it with nothing changed; pressed again it bakes the range."""
    print("gui: Bake Morph runs modally, the status bar counts the frames, Esc cancels it")
    scene.bind(bar, 'TETRAHEDRALIZE', quality=2.0, max_volume=0.0005)
    twist = scene.simple_deform_key(bar, 'TWIST', 90.0)
    bar.tetdeform_morph.targets.add().shape_key = twist
    scene.activate(bar)
    bpy.ops.object.tetdeform_morph()
    name = bar.tetdeform_morph.name
    for frame, value in ((1, 0.0), (200, 1.0)):
        bar[name] = value
        bar.keyframe_insert(f'["{name}"]', frame=frame)
    bpy.context.scene.frame_start, bpy.context.scene.frame_end = 1, 200
    statuses = []
    run_class = addon.morph_bake.MorphBakeRun
    status = run_class.status
    run_class.status = lambda run: statuses.append(status(run)) or statuses[-1]
    before = bar.data.shape_keys.key_blocks.keys()
    with override():
        result = bpy.ops.object.tetdeform_morph_bake('INVOKE_DEFAULT')
    check(result == {'RUNNING_MODAL'}, "Bake Morph runs modally")
    yield from wait_until(lambda: len(set(statuses)) > 2, "the status to move on")
    press('ESC', x, y)
    yield 0.5
    check(statuses[0] == "frame 1 of 200" and len(set(statuses)) > 2,
          f"the status bar said '{statuses[0]}', then '{statuses[-1]}'")
    check(bar.data.shape_keys.key_blocks.keys() == before, "the cancelled bake wrote nothing")
    check(finished_bakes() == 0, "it did not finish")
    run_class.status = status
    bpy.context.scene.frame_end = 48
    started = time.monotonic()
    with override():
        bpy.ops.object.tetdeform_morph_bake('INVOKE_DEFAULT')
    yield from wait_until(lambda: finished_bakes() == 1, "Bake Morph to finish", 120.0)
    pressed = time.monotonic() - started
    names = addon.animation_io.owned_keys(bar, addon.morph_bake.bake_prefix(name))
    check(len(names) == 48, f"pressed again, it baked 48 frames in {pressed:.2f} s")
    started = time.monotonic()
    bpy.ops.object.tetdeform_morph_bake()
    print(f"  the same bake run synchronously (as in blender -b): "
          f"{time.monotonic() - started:.2f} s")


def bake_handles():
    """Bake Handles pressed with two bars selected: Esc cancels it with nothing changed; pressed
    again, the status bar and the panel say frame N of M and the time left; one undo step takes
    both bakes back; the synchronous bake (what blender -b runs) then bakes the same frames."""
    print("gui: Bake Handles on two selected bars: Esc, frame N of M and the time left, one undo")
    scene.clear_scene()
    for location, degrees in (((0.0, 0.0, 0.0), 60.0), ((3.0, 0.0, 0.0), -60.0)):
        bar, empty = scene.bar_scene(location=location, degrees=0.0)
        scene.key_bend(bar, empty, list(range(1, 41)), degrees=degrees)
        bar.tetdeform_bake.output = 'KEYS'
    names = ["Bar", "Bar.001"]
    bpy.context.scene.frame_start, bpy.context.scene.frame_end = 1, 40
    bpy.context.scene.frame_set(5)
    scene.activate(bpy.data.objects[names[0]])
    bpy.data.objects[names[1]].select_set(True)
    with override():
        bpy.ops.ed.undo_push(message="Before the bake")
    with override():
        bpy.ops.object.tetdeform_bake('INVOKE_DEFAULT')
    yield from wait_until(lambda: addon.animation_io.RUNNING, "the bake to start")
    x, y = centre(view3d()[1])
    press('ESC', x, y)
    yield 0.5
    prefix = addon.bake.DEFAULT_PREFIX
    check(not addon.animation_io.RUNNING and not any(
        addon.animation_io.owned_keys(bpy.data.objects[name], prefix) for name in names)
        and bpy.context.scene.frame_current == 5, "Esc cancels it: nothing written, frame 5")
    statuses = []

    def finished():
        text = addon.animation_io.running_status(bpy.data.objects[names[1]],
                                                 "object.tetdeform_bake")
        if text is not None and text not in statuses:
            statuses.append(text)
        return bpy.data.objects[names[1]].tetdeform_bake.has_stats

    with override():
        result = bpy.ops.object.tetdeform_bake('INVOKE_DEFAULT')
    check(result == {'RUNNING_MODAL'}, "Bake Handles runs modally")
    yield from wait_until(finished, "Bake Handles to finish", 300.0)
    pattern = r"frame \d+ of 80 \('Bar(\.001)?', object [12] of 2\)(, about \d+ (s|min) left)?"
    check(statuses and statuses[0].startswith("frame 1 of 80")
          and all(re.fullmatch(pattern, text) for text in statuses)
          and any(text.endswith("left") for text in statuses),
          f"the status said '{statuses[0]}' ... '{statuses[-1]}' ({len(statuses)} in all)")
    pressed = {name: {key: positions(bpy.data.objects[name], key) for key in
                      addon.animation_io.owned_keys(bpy.data.objects[name], prefix)}
               for name in names}
    check(all(len(keys) == 40 for keys in pressed.values()), "both bars baked 40 frames")
    check(bpy.context.scene.frame_current == 5, "the frame is back at 5")
    with override():
        bpy.ops.ed.undo()
    yield 0.5
    check(not any(addon.animation_io.owned_keys(bpy.data.objects[name], prefix)
                  for name in names), "one undo takes both bakes back")
    bpy.ops.object.tetdeform_bake()
    for name in names:
        obj = bpy.data.objects[name]
        worst = max(np.abs(positions(obj, key) - points).max()
                    for key, points in pressed[name].items())
        check(worst <= 1e-6 and obj.tetdeform_bake.stat_inverted == 0,
              f"'{name}': the synchronous bake equals the pressed one (worst {worst:.1e}), "
              "0 inverted tets")


if __name__ == "__main__":  # test_bind_gui.py imports the helpers above
    window_driver.run(steps())
