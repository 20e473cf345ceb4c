"""Bake Handles: a 24-frame Empty animation of the bar baked to keyed shape keys and to a PC2
point cache played by a Mesh Cache modifier. At every frame the evaluated mesh is the frame's
solve (each from the frame before, 0 inverted tets); rebaking replaces the bake and leaves the
user's keys and the mesh alone, and Clear Bake leaves no F-curve of it even after a frame key
was deleted by hand; a frame that cannot be reached stops the bake and keeps the
frames before it; the bake survives saving and reloading; Suzanne in a voxel cage bakes too.
Two bars selected bake in one press, each with its own settings, frame for frame as each baked
alone; a set-up error on one refuses both, a frame one cannot reach stops that one only."""
import os
import sys
import tempfile

import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import support  # noqa: E402
from support import addon, check, expect_error, gathering, positions, results, scene  # noqa: E402

FRAMES = list(range(1, 25))
animation_io, bake = addon.animation_io, addon.bake
TMP = tempfile.mkdtemp(prefix="tetdeform_bake_")


def animated_bar():
    scene.clear_scene()
    bar, empty = scene.bar_scene(degrees=0)
    scene.key_bend(bar, empty, FRAMES, degrees=90)
    bpy.context.scene.frame_start, bpy.context.scene.frame_end = FRAMES[0], FRAMES[-1]
    # A key of the user's own, animated: a bake must leave it alone.
    bar.shape_key_add(name="Basis", from_mix=False)
    own = bar.shape_key_add(name="Mine", from_mix=False)
    own.value = 0.0
    own.keyframe_insert("value", frame=1)
    return bar


def reference_frames(bar, frames_=FRAMES):
    """The chain of solves a bake makes, solved here one by one: object points per frame."""
    frames, previous = [], None
    for frame in frames_:
        bpy.context.scene.frame_set(frame)
        result = gathering.gather(bar, start=previous).solve()
        assert result.ok and result.stats["inverted"] == 0, result.stats
        check_flip_free(result)
        frames.append(results.result_object_points(bar, result))
        previous = result
    print(f"  ok, {len(frames)} reference frames solved, each flip-free")
    bpy.context.scene.frame_set(1)
    return frames


def check_flip_free(result):
    quality = addon.metrics(result.problem.mesh, result.positions)
    assert quality["inverted"] == 0 and quality["min_det"] > 0, quality


def check_playback(bar, reference, what, frames=FRAMES):
    worst = 0.0
    for frame, expected in zip(frames, reference):
        bpy.context.scene.frame_set(frame)
        worst = max(worst, np.abs(animation_io.evaluated_positions(bpy.context, bar)
                                  - expected).max())
    check(worst < 1e-5, f"{what}: the evaluated mesh at each frame is that frame's solve "
                        f"(worst {worst:.2e})")


def bake_to_keys(bar, rest, reference):
    print("bake: 24 frames to shape keys")
    settings = bar.tetdeform_bake
    settings.output = 'KEYS'
    scene.activate(bar)
    bpy.ops.object.tetdeform_bake()
    names = animation_io.owned_keys(bar, bake.DEFAULT_PREFIX)
    check(names == [f"TetDeform Bake {f:04d}" for f in FRAMES], "one key per frame, in order")
    check(settings.stat_frames == 24 and settings.stat_inverted == 0 and settings.stat_min_det > 0,
          f"24 frames baked, 0 inverted tets, min det J {settings.stat_min_det:.3f}")
    blocks = bar.data.shape_keys.key_blocks
    for frame in (FRAMES[0], 12, FRAMES[-1]):
        bpy.context.scene.frame_set(frame)
        on = [name for name in names if blocks[name].value == 1.0]
        others = [blocks[name].value for name in names if name not in on]
        check(on == [f"TetDeform Bake {frame:04d}"] and not any(others),
              f"at frame {frame} exactly its key is on")
    curves = scene.fcurves(bar.data.shape_keys)
    check(all(k.interpolation == 'CONSTANT' for c in curves if "TetDeform Bake" in c.data_path
              for k in c.keyframe_points), "the keys switch with CONSTANT interpolation")
    check_playback(bar, reference, "keys")
    check(np.array_equal(positions(bar), rest) and np.array_equal(positions(bar, "Basis"), rest),
          "the mesh and Basis are unchanged")


def rebake_replaces(bar, reference):
    print("bake: rebaking replaces the keys, the user's key stays")
    keys = bar.data.shape_keys
    before = len(keys.key_blocks)
    bpy.ops.object.tetdeform_bake()
    check(len(keys.key_blocks) == before, f"still {before} keys after a rebake")
    paths = [c.data_path for c in scene.fcurves(keys)]
    check(len(paths) == len(set(paths)) == len(FRAMES) + 1,
          "one F-curve per frame key and the user's own")
    check("Mine" in keys.key_blocks and 'key_blocks["Mine"].value' in paths,
          "the user's key and its F-curve are still there")
    check_playback(bar, reference, "rebaked keys")


def clear_after_a_key_deleted_by_hand(bar, reference):
    print("bake: Clear Bake after a frame key was deleted by hand leaves no F-curve of the bake")
    keys = bar.data.shape_keys
    name = "TetDeform Bake 0012"
    bar.shape_key_remove(keys.key_blocks[name])
    path = f'key_blocks["{name}"].value'
    left = any(c.data_path == path for c in scene.fcurves(keys))
    print(f"  the deleted key's F-curve {'is left' if left else 'went with it'} on Blender "
          f"{bpy.app.version_string}")
    scene.activate(bar)
    bpy.ops.object.tetdeform_bake_clear()
    paths = [c.data_path for c in scene.fcurves(keys)]
    check(paths == ['key_blocks["Mine"].value'],
          f"only the user's own F-curve is left ({len(paths)} F-curves)")
    bpy.ops.object.tetdeform_bake()
    check_playback(bar, reference, "keys baked again")


def bake_to_point_cache(bar, rest, reference):
    print("bake: 24 frames to a PC2 point cache and a Mesh Cache modifier")
    settings = bar.tetdeform_bake
    settings.output = 'POINT_CACHE'
    settings.cache_file = os.path.join(TMP, "bar.pc2")
    bpy.ops.object.tetdeform_bake()
    check(not animation_io.owned_keys(bar, bake.DEFAULT_PREFIX), "the frame keys were replaced")
    modifier = bar.modifiers.get(bake.DEFAULT_PREFIX)
    check(modifier is not None and modifier.cache_format == 'PC2', "a Mesh Cache modifier (PC2)")
    start, rate, data = animation_io.read_pc2(settings.cache_file)
    check(start == FRAMES[0] and rate == 1.0 and data.shape == (24, len(rest), 3),
          f"the file holds 24 samples of {len(rest)} points from frame {start:g}")
    check_playback(bar, reference, "point cache")
    bpy.ops.object.tetdeform_bake()
    check(len([m for m in bar.modifiers if m.type == 'MESH_CACHE']) == 1,
          "a rebake keeps one Mesh Cache modifier")
    check(np.array_equal(positions(bar), rest), "the mesh is unchanged")


def save_reload(reference):
    print("bake: save, reload, still plays")
    path = os.path.join(TMP, "bake.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    bpy.ops.wm.open_mainfile(filepath=path)
    bar = bpy.data.objects["Bar"]
    check_playback(bar, reference, "reloaded point cache")
    bar.tetdeform_bake.output = 'KEYS'
    scene.activate(bar)
    bpy.ops.object.tetdeform_bake()
    check(bar.modifiers.get(bake.DEFAULT_PREFIX) is None, "baking to keys removes the modifier")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    bpy.ops.wm.open_mainfile(filepath=path)
    check_playback(bpy.data.objects["Bar"], reference, "reloaded keys")
    return bpy.data.objects["Bar"]


def cancelled(bar):
    print("bake: Esc (a cancelled job) changes nothing")
    before = bar.data.shape_keys.key_blocks.keys()
    bpy.context.scene.frame_set(3)
    run = bake.BakeRun(bpy.context, bar)
    job = run.next_job()
    job.cancel()
    run.abort()
    check(bar.data.shape_keys.key_blocks.keys() == before and bpy.context.scene.frame_current == 3,
          "no key was written and the frame is back")
    blocks = bar.data.shape_keys.key_blocks
    check(not any(blocks[name].mute for name in animation_io.owned_keys(bar, bake.DEFAULT_PREFIX)),
          "the previous bake's keys are on again")


def unreachable_frame(bar):
    print("bake: an unreachable frame stops the bake, the frames before it are kept")
    empty = bar.tetdeform.handles[0].control
    empty.scale = (1.0, 1.0, -1.0)  # mirrored from frame 13 on: no mesh follows without inverting
    empty.keyframe_insert("scale", frame=13)
    empty.scale = (1.0, 1.0, 1.0)
    empty.keyframe_insert("scale", frame=12)
    for curve in scene.fcurves(empty):
        for point in curve.keyframe_points:
            point.interpolation = 'CONSTANT'
    scene.activate(bar)
    bpy.context.scene.frame_set(5)
    expect_error(bpy.ops.object.tetdeform_bake, "frame 13")
    names = animation_io.owned_keys(bar, bake.DEFAULT_PREFIX)
    check(names == [f"TetDeform Bake {f:04d}" for f in range(1, 13)],
          "frames 1..12 were baked and kept")
    check(bpy.context.scene.frame_current == 5, "the current frame is back where it was")
    print("bake: a frame the solver cannot reach within Max Iterations")
    curves = scene.fcurves(empty)
    curves.remove(curves.find("scale", index=2))
    empty.scale = (1.0, 1.0, 1.0)
    bpy.context.scene.frame_set(8)
    empty.location.z -= 8.0  # a jump through the anchored bottom at frame 8
    empty.keyframe_insert("location", frame=8)
    bar.tetdeform.max_iterations = 1
    expect_error(bpy.ops.object.tetdeform_bake, "frame 8 was not reached within max iterations")
    check(animation_io.owned_keys(bar, bake.DEFAULT_PREFIX)[-1] == "TetDeform Bake 0007",
          "frames 1..7 were kept")
    bar.tetdeform.max_iterations = 200


def errors(bar):
    print("bake: errors")
    settings = bar.tetdeform_bake
    kept = animation_io.owned_keys(bar, bake.DEFAULT_PREFIX)
    settings.output, settings.cache_file = 'POINT_CACHE', "/proc/tetdeform/bar.pc2"
    scene.activate(bar)
    expect_error(bpy.ops.object.tetdeform_bake, "cannot write the point cache")
    check(animation_io.owned_keys(bar, bake.DEFAULT_PREFIX) == kept
          and not any(bar.data.shape_keys.key_blocks[name].mute for name in kept),
          "the previous bake is left as it was")
    settings.output = 'KEYS'
    settings.use_scene_range = False
    settings.frame_start, settings.frame_end = 10, 5
    expect_error(bpy.ops.object.tetdeform_bake, "empty")
    settings.use_scene_range = True
    settings.output, settings.cache_file = 'POINT_CACHE', ""
    bpy.ops.wm.read_homefile(use_empty=True)  # an unsaved file: nowhere to put '//bar.pc2'
    bar = animated_bar()
    bar.tetdeform_bake.output = 'POINT_CACHE'
    expect_error(bpy.ops.object.tetdeform_bake, "save the file")
    bar.tetdeform.handles[0].control = None
    bar.tetdeform_bake.output = 'KEYS'
    expect_error(bpy.ops.object.tetdeform_bake, "no control")
    check(bar.data.shape_keys.key_blocks.keys() == ["Basis", "Mine"], "nothing was written")


def suzanne_in_a_cage():
    print("bake: Suzanne in a voxel cage, the ear keyed over 6 frames")
    scene.clear_scene()
    suzanne, empty = scene.suzanne_scene()
    start = empty.location.z
    frames = list(range(1, 7))
    for number, frame in enumerate(frames):  # the turned ear rises a little more each frame
        empty.location.z = start + 0.05 * number
        empty.keyframe_insert("location", frame=frame)
    bpy.context.scene.frame_start, bpy.context.scene.frame_end = frames[0], frames[-1]
    reference = reference_frames(suzanne, frames)
    scene.activate(suzanne)
    suzanne.tetdeform_bake.output = 'KEYS'
    bpy.ops.object.tetdeform_bake()
    check_playback(suzanne, reference, "cage bind", frames)


def baked_keys(obj, prefix=bake.DEFAULT_PREFIX):
    """{key name: (#V, 3) positions} of obj's baked frame keys."""
    return {name: positions(obj, name) for name in animation_io.owned_keys(obj, prefix)}


def select(objects):
    """Selects objects, the first active."""
    scene.activate(objects[0])
    for obj in objects[1:]:
        obj.select_set(True)


def two_bars():
    """Two bound bars bending differently, the second with its own prefix and range (3..18),
    and a plane (selected too, not a TetDeform object: not baked)."""
    scene.clear_scene()
    first = animated_bar()
    second, empty = scene.bar_scene(location=(3.0, 0.0, 0.0), degrees=0)
    scene.key_bend(second, empty, FRAMES, degrees=-60)
    settings = second.tetdeform_bake
    settings.key_prefix, settings.use_scene_range = "Second", False
    settings.frame_start, settings.frame_end = 3, 18
    bpy.ops.mesh.primitive_plane_add(location=(0.0, 4.0, 0.0))
    for obj in (first, second):
        obj.tetdeform_bake.output = 'KEYS'
    return first, second, bpy.context.active_object


def several_objects():
    print("bake: two bars selected bake in one press, each as it would alone")
    first, second, plane = two_bars()
    alone = {}
    for obj in (first, second):
        select([obj])
        bpy.ops.object.tetdeform_bake()
        alone[obj.name] = baked_keys(obj, obj.tetdeform_bake.key_prefix)
        bpy.ops.object.tetdeform_bake_clear()
    check(len(alone[first.name]) == 24 and len(alone[second.name]) == 16,
          "baked alone: 24 frames of the first, frames 3..18 of the second")
    bpy.context.scene.frame_set(7)
    select([second, first, plane])
    bpy.ops.object.tetdeform_bake()
    for obj in (first, second):
        together = baked_keys(obj, obj.tetdeform_bake.key_prefix)
        check(together.keys() == alone[obj.name].keys(), f"'{obj.name}': the same frame keys")
        worst = max(np.abs(together[name] - alone[obj.name][name]).max() for name in together)
        check(worst <= 1e-6, f"'{obj.name}': each frame as baked alone (worst {worst:.1e})")
        stats = obj.tetdeform_bake
        check(stats.stat_inverted == 0 and stats.stat_min_det > 0,
              f"'{obj.name}': 0 inverted tets, min det J {stats.stat_min_det:.3f}")
    check(plane.data.shape_keys is None, "the selected plane (no bind, no handles) is left alone")
    check(bpy.context.scene.frame_current == 7, "the current frame is back where it was")

    print("bake: a set-up error on one of them refuses the bake, nothing changes")
    kept = {obj.name: baked_keys(obj, obj.tetdeform_bake.key_prefix) for obj in (first, second)}
    control = first.tetdeform.handles[0].control
    first.tetdeform.handles[0].control = None
    select([second, first])
    expect_error(bpy.ops.object.tetdeform_bake, "'Bar': Handle 'Top' has no control object")
    for obj in (first, second):
        now = baked_keys(obj, obj.tetdeform_bake.key_prefix)
        check(now.keys() == kept[obj.name].keys()
              and all(np.array_equal(now[k], kept[obj.name][k]) for k in now),
              f"'{obj.name}': its bake is as it was")
    first.tetdeform.handles[0].control = control

    print("bake: a frame one of them cannot reach stops that one, the other is baked")
    bpy.context.scene.frame_set(8)
    control.location.z -= 8.0  # a jump through the anchored bottom at frame 8
    control.keyframe_insert("location", frame=8)
    first.tetdeform.max_iterations = 1
    bpy.ops.object.tetdeform_bake_clear()
    select([second, first])
    expect_error(bpy.ops.object.tetdeform_bake, "'Bar': Frame 8 was not reached")
    check(len(baked_keys(first)) == 7, "the first kept frames 1..7")
    together = baked_keys(second, "Second")
    check(together.keys() == alone[second.name].keys() and all(
        np.abs(together[k] - alone[second.name][k]).max() <= 1e-6 for k in together),
        "the second was baked whole, as alone")


bar = animated_bar()
rest = positions(bar)
reference = reference_frames(bar)
bake_to_keys(bar, rest, reference)
rebake_replaces(bar, reference)
clear_after_a_key_deleted_by_hand(bar, reference)
bake_to_point_cache(bar, rest, reference)
bar = save_reload(reference)
cancelled(bar)
unreachable_frame(bar)
errors(bar)
suzanne_in_a_cage()
several_objects()
print("test_bake: all passed")
