"""What a character animator's scene does to the bakes and Transfer (issue 26): a morph slider
played by the NLA (its action pushed down into a strip) or by a driver bakes the values the
animation system gives at each frame, its ends exactly Basis and the To key; two objects whose
shape keys share one action: a bake or clear of one that would switch the other's frame keys is
refused, nothing changed, and once the action is made single-user the other object's evaluated
mesh stays exactly where it was; Transfer takes a source whose only animation is the point cache
its bake wrote, and stores the target's .pc2 relative to the saved .blend as the bake does."""
import os
import sys
import tempfile

import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from support import (addon, check, expect_error, frames_shown, positions,  # noqa: E402
                     proportioned_copy, scene, tip_turn)

animation_io, bake, morph, morph_bake = (addon.animation_io, addon.bake, addon.morph,
                                         addon.morph_bake)
NAME = morph.DEFAULT_NAME
FRAMES = list(range(1, 13))
TMP = tempfile.mkdtemp(prefix="tetdeform_character_")


def moved(before, after):
    return max(np.abs(a - b).max() for a, b in zip(before, after))


def read_slider(bar):
    """The slider's values over FRAMES as Bake Morph reads them (before it solves)."""
    run = morph_bake.MorphBakeRun(bpy.context, bar)
    run.prepare(bpy.context, [run])
    return np.array(run.values)


def morphed_bar():
    """A 1 x 1 x 6 bar morphed to a 120 degree twist (3 in-betweens, bottom anchored), its
    slider keyed 0 on frame 1 and 1 on frame 12 (eased)."""
    scene.clear_scene()
    bpy.ops.mesh.tetdeform_bar_add(cells=(3, 3, 18), size=(1.0, 1.0, 6.0))
    bar = bpy.context.active_object
    scene.vertex_group(bar, "Bottom", lambda co: co.z < 1e-4)
    scene.bind(bar, 'TETRAHEDRALIZE', quality=2.0, max_volume=0.002)
    twist = scene.simple_deform_key(bar, 'TWIST', 120)
    bar.tetdeform_morph.targets.add().shape_key = twist
    bar.tetdeform_morph.inbetweens = 3
    bar.tetdeform_morph.anchor_group = "Bottom"
    bar.tetdeform_morph_bake.output = 'KEYS'
    bpy.context.scene.frame_start, bpy.context.scene.frame_end = FRAMES[0], FRAMES[-1]
    scene.activate(bar)
    bpy.ops.object.tetdeform_morph()
    for frame, value in ((FRAMES[0], 0.0), (FRAMES[-1], 1.0)):
        bar[NAME] = value
        bar.keyframe_insert(f'["{NAME}"]', frame=frame)
    return bar, twist


def check_ends(bar, twist, what):
    """The bake's first frame (slider 0) is Basis, its last (slider 1) the To key."""
    for frame, shape, name in ((FRAMES[0], positions(bar), "Basis"),
                               (FRAMES[-1], positions(bar, twist), "the To key")):
        bpy.context.scene.frame_set(frame)
        error = np.abs(animation_io.evaluated_positions(bpy.context, bar) - shape).max()
        check(error < 1e-6, f"{what}: frame {frame} shows {name} ({error:.1e})")
    bpy.context.scene.frame_set(FRAMES[0])


def nla_slider():
    print("character: a morph slider played by an NLA strip bakes as its keyframes do")
    bar, twist = morphed_bar()
    curve = scene.fcurves(bar).find(f'["{NAME}"]')
    keyed = np.array([curve.evaluate(f) for f in FRAMES])
    bpy.ops.object.tetdeform_morph_bake()
    settings = bar.tetdeform_morph_bake
    check(settings.stat_inverted == 0 and settings.stat_min_det > 0,
          f"keyed: 0 inverted tets (min det J {settings.stat_min_det:.3f})")
    played = frames_shown(bar, FRAMES)
    bpy.ops.object.tetdeform_morph_bake_clear()
    animation = bar.animation_data
    action = animation.action
    slot = animation.action_slot if animation_io.SLOTTED_ACTIONS else None
    strip = animation.nla_tracks.new().strips.new(action.name, FRAMES[0], action)
    if slot is not None:
        strip.action_slot = slot
    animation.action = None  # pushed down: the strip alone plays the slider
    bar[NAME] = 0.5  # what an F-curve reader would bake on every frame
    check(scene.fcurves(bar) is None, "the slider has no action of its own (the NLA plays it)")
    values = read_slider(bar)
    worst = np.abs(values - keyed).max()
    mid = ", ".join(f"{f}: {v:.3f}" for f, v in zip(FRAMES[3::3], values[3::3]))
    check(worst < 1e-6, f"Bake Morph reads the strip's values ({mid}), the keyframes' to "
                        f"{worst:.1e}")
    bpy.ops.object.tetdeform_morph_bake()
    check(settings.stat_inverted == 0 and settings.stat_min_det > 0,
          f"NLA: 0 inverted tets (min det J {settings.stat_min_det:.3f})")
    check_ends(bar, twist, "NLA")
    worst = moved(played, frames_shown(bar, FRAMES))
    check(worst < 1e-6, f"NLA: every frame shows what the keyed slider baked (worst {worst:.1e})")
    bpy.ops.object.tetdeform_morph_bake_clear()
    animation.nla_tracks.remove(animation.nla_tracks[0])
    print("character: a slider driven by the frame bakes the driver's values")
    driver = bar.driver_add(f'["{NAME}"]').driver
    driver.type = 'SCRIPTED'
    driver.expression = f"(frame - {FRAMES[0]}) / {FRAMES[-1] - FRAMES[0]}"
    values = read_slider(bar)
    linear = np.linspace(0.0, 1.0, len(FRAMES))
    check(np.abs(values - linear).max() < 1e-6, "Bake Morph reads the driver's values (linear "
                                                "from 0 to 1)")
    bpy.ops.object.tetdeform_morph_bake()
    check(settings.stat_inverted == 0, "driven: 0 inverted tets")
    check_ends(bar, twist, "driven")
    return bar


def shared_morph(bar):
    print("character: Bake Morph and its clears on shape keys whose action a copy shares")
    copy = bar.copy()
    copy.data = bar.data.copy()  # the Key is copied, its action shared (and its slot)
    copy.location.x = 3.0
    bpy.context.collection.objects.link(copy)
    action = bar.data.shape_keys.animation_data.action
    check(copy.data.shape_keys.animation_data.action == action,
          f"the copy's shape keys play the same action '{action.name}'")
    frames = [FRAMES[0], 6, FRAMES[-1]]
    state = [frames_shown(obj, frames) for obj in (bar, copy)]
    keys = [k.name for k in bar.data.shape_keys.key_blocks]
    curves = sorted(c.data_path for c in scene.fcurves(bar.data.shape_keys))
    scene.activate(bar)
    expect_error(bpy.ops.object.tetdeform_morph_bake, "single-user")
    expect_error(bpy.ops.object.tetdeform_morph_bake_clear, "single-user")
    expect_error(bpy.ops.object.tetdeform_morph_clear, "single-user")
    check(keys == [k.name for k in bar.data.shape_keys.key_blocks] and
          curves == sorted(c.data_path for c in scene.fcurves(bar.data.shape_keys)),
          "the keys and keyframes are as they were")
    for obj, before in zip((bar, copy), state):
        check(moved(before, frames_shown(obj, frames)) == 0.0, f"'{obj.name}' shows what it did")
    bpy.data.objects.remove(copy)


def animated_bars():
    """Two bars side by side, each bending its top by an Empty over 4 frames (Bar1 60 degrees,
    Bar2 90), each baked to its own frame keys."""
    scene.clear_scene()
    bars = []
    for number, degrees in enumerate((60, 90)):
        bar, empty = scene.bar_scene(location=(3.0 * number, 0.0, 0.0), degrees=0)
        bar.name = f"Bar{number + 1}"
        scene.key_bend(bar, empty, FRAMES[:4], degrees=degrees)
        bar.tetdeform_bake.output = 'KEYS'
        bars.append(bar)
    bpy.context.scene.frame_start, bpy.context.scene.frame_end = FRAMES[0], FRAMES[3]
    for bar in bars:
        scene.activate(bar)
        bpy.ops.object.tetdeform_bake()
        check(bar.tetdeform_bake.stat_inverted == 0, f"'{bar.name}' baked, 0 inverted tets")
    return bars


def key_state(bar):
    keys = bar.data.shape_keys
    return ([(k.name, k.mute) for k in keys.key_blocks],
            sorted(c.data_path for c in scene.fcurves(keys)))


def shared_action():
    print("character: two bars whose shape keys share one action (and slot)")
    bar1, bar2 = animated_bars()
    frames = FRAMES[:4]
    bar1_before = frames_shown(bar1, frames)
    animation = bar1.data.shape_keys.animation_data
    shared = bar2.data.shape_keys.animation_data
    shared.action = animation.action
    if animation_io.SLOTTED_ACTIONS:
        shared.action_slot = animation.action_slot
    bar2_before, bar2_keys = frames_shown(bar2, frames), key_state(bar2)
    scene.activate(bar2)
    bpy.context.scene.frame_end = FRAMES[2]  # a shorter bake would leave Bar1's last key on
    expect_error(bpy.ops.object.tetdeform_bake, "make the action single-user")
    expect_error(bpy.ops.object.tetdeform_bake_clear, "make the action single-user")
    check(moved(bar1_before, frames_shown(bar1, frames)) == 0.0 and key_state(bar2) == bar2_keys
          and moved(bar2_before, frames_shown(bar2, frames)) == 0.0,
          "refused: Bar1 and Bar2 show what they did, Bar2's keys and keyframes as they were")
    print("character: made single-user as the message says, Bar2 bakes and clears alone")
    action = animation.action
    shared.action = action.copy()  # what the number button next to the action's name does
    if animation_io.SLOTTED_ACTIONS:
        shared.action_slot = next(s for s in shared.action.slots
                                  if s.identifier == animation.action_slot.identifier)
    bpy.ops.object.tetdeform_bake()
    check(bar2.tetdeform_bake.stat_inverted == 0, "Bar2 baked, 0 inverted tets")
    bpy.context.scene.frame_set(frames[-1])
    keys = bar1.data.shape_keys
    # Basis is left out: its value plays no part (and reads 1 on Blender 5.2).
    on = [k.name for k in keys.key_blocks if k.value > 0 and k != keys.reference_key]
    check(on == [f"{bake.DEFAULT_PREFIX} {frames[-1]:04d}"], f"on Bar1 one frame key is on {on}")
    worst = moved(bar1_before, frames_shown(bar1, frames))
    check(worst == 0.0, f"after Bar2's bake Bar1 is untouched (max vertex move {worst})")
    bpy.ops.object.tetdeform_bake_clear()
    worst = moved(bar1_before, frames_shown(bar1, frames))
    check(worst == 0.0, f"after Bar2's Clear Bake Bar1 is untouched (max vertex move {worst})")
    check(not animation_io.owned_keys(bar2, bake.DEFAULT_PREFIX), "Bar2's frame keys are gone")


def point_cache_source():
    print("character: Transfer from a source whose only animation is its baked point cache")
    scene.clear_scene()
    bpy.ops.wm.save_as_mainfile(filepath=os.path.join(TMP, "character.blend"))
    source, empty = scene.bar_scene(degrees=0)
    frames = FRAMES[:4]
    scene.key_bend(source, empty, frames, degrees=90)
    bpy.context.scene.frame_start, bpy.context.scene.frame_end = frames[0], frames[-1]
    source.tetdeform_bake.output = 'POINT_CACHE'
    bpy.ops.object.tetdeform_bake()
    stored = source.modifiers[bake.DEFAULT_PREFIX].filepath
    check(source.data.shape_keys is None and stored == f"//{source.name}.pc2",
          f"the source has no shape keys, its bake plays {stored}")
    target = proportioned_copy(source, "Target", 1.2)
    target.tetdeform_transfer.source = source
    bpy.ops.object.tetdeform_transfer()
    modifier = target.modifiers.get(bake.DEFAULT_PREFIX)
    check(modifier is not None and modifier.type == 'MESH_CACHE', "the target plays a Mesh Cache")
    check(modifier.filepath == f"//{target.name} {bake.DEFAULT_PREFIX}.pc2",
          f"stored relative to the .blend, as the bake's: {modifier.filepath}")
    settings = target.tetdeform_transfer
    check(settings.stat_inverted == 0 and settings.stat_unmatched == 0,
          f"{len(frames)} frames transferred, every tet matched, 0 inverted")
    _start, _rate, written = animation_io.read_pc2(bpy.path.abspath(modifier.filepath))
    rest, target_rest = positions(source), positions(target)
    top = np.flatnonzero(rest[:, 2] > rest[:, 2].max() - 1e-4)
    turns = []
    for frame, points, source_points in zip(frames, written, frames_shown(source, frames)):
        bpy.context.scene.frame_set(frame)
        error = np.abs(animation_io.evaluated_positions(bpy.context, target) - points).max()
        assert error < 1e-6, (frame, error)
        turns.append((tip_turn(rest, source_points, top), tip_turn(target_rest, points, top)))
    check(np.abs(written[0] - target_rest).max() < 1e-5, "frame 1 (the rest pose) is the rest")
    print("  top turns (source, target): " + ", ".join(f"{s:.1f}/{t:.1f}" for s, t in turns))
    ratios = [t / s for s, t in turns[1:]]
    check(0.7 < min(ratios) and max(ratios) - min(ratios) < 0.01,
          f"each frame shows the target bending as the source does, its thicker top turning "
          f"less by the same ratio on every frame ({min(ratios):.3f} to {max(ratios):.3f})")
    bpy.context.scene.frame_set(frames[0])
    print("character: the folder moved, the target's cache is found")
    bpy.ops.wm.save_mainfile()
    moved_to = os.path.join(TMP, "moved")
    os.makedirs(moved_to)
    for name in os.listdir(TMP):
        if name.endswith((".pc2", ".blend")):
            os.rename(os.path.join(TMP, name), os.path.join(moved_to, name))
    bpy.ops.wm.open_mainfile(filepath=os.path.join(moved_to, "character.blend"))
    target = bpy.data.objects["Target"]
    bpy.context.scene.frame_set(frames[-1])
    error = np.abs(animation_io.evaluated_positions(bpy.context, target) - written[-1]).max()
    check(os.path.isfile(bpy.path.abspath(target.modifiers[bake.DEFAULT_PREFIX].filepath))
          and error < 1e-6, f"after the move the target plays its last frame ({error:.1e})")


point_cache_source()  # first: the file it saves holds nothing of the other scenes
bar = nla_slider()
shared_morph(bar)
shared_action()
print("test_character_animation: all passed")
