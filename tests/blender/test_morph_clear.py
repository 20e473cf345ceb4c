"""Clear Morph and the drivers of in-betweens deleted by hand (issue 19, item 8). Blender 3.4's
shape_key_remove keeps a removed key's driver, which is then invalid and reported whenever the
dependency graph is rebuilt. Clear Morph removes the in-betweens, their drivers and the bake
(the slider with its keyframes only when asked); Remove Broken Drivers and Morph itself remove
the drivers left of in-betweens deleted by hand. Each time, no driver points to a missing key,
nothing prints "invalid driver", and the object's own keys and animation are as they were."""
import ctypes
import os
import sys
import tempfile

import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from support import addon, check, delete_key_by_hand, expect_error, positions, scene  # noqa: E402

animation_io, morph, morph_bake = addon.animation_io, addon.morph, addon.morph_bake
NAME = morph.DEFAULT_NAME
SLIDER = animation_io.property_path(NAME)


def curve_data(curve):
    points = np.empty(2 * len(curve.keyframe_points))
    curve.keyframe_points.foreach_get("co", points)
    driver = curve.driver
    if driver is None:
        return tuple(points)
    return (driver.expression, tuple((v.name, v.targets[0].id, v.targets[0].data_path)
                                     for v in driver.variables))


def snapshot(obj):
    """The object's keys (positions, values, mutes), their F-curves and drivers, the object's
    F-curves and custom properties, to compare: on frame 1, where the keyframes and drivers
    have set the values."""
    bpy.context.scene.frame_set(1)
    keys = obj.data.shape_keys
    blocks = {k.name: (positions(obj, k.name).tobytes(), k.value, k.mute, k.relative_key.name)
              for k in keys.key_blocks}
    key_curves = {c.data_path: curve_data(c) for c in animation_io.fcurves(keys) or ()}
    drivers = {c.data_path: curve_data(c) for c in keys.animation_data.drivers}
    object_curves = {c.data_path: curve_data(c) for c in animation_io.fcurves(obj) or ()}
    return {"keys": blocks, "key curves": key_curves, "drivers": drivers,
            "object curves": object_curves,
            "properties": {k: v for k, v in obj.items() if isinstance(v, (int, float, str))},
            "modifiers": [m.name for m in obj.modifiers]}


def users_scene():
    """The bar with a twist key to morph to and animation of its own: a key keyed over frames,
    a key driven by a custom property, the object's location keyed."""
    scene.clear_scene()
    bar, _empty = scene.bar_scene(degrees=0)
    twist = scene.simple_deform_key(bar, 'TWIST', 90)
    keys = bar.data.shape_keys
    for name, offset in (("Brow", 0.1), ("Lid", -0.1)):
        key = bar.shape_key_add(name=name, from_mix=False)
        key.data.foreach_set("co", (positions(bar) + offset).astype(np.float32).ravel())
    for frame, value in ((1, 0.0), (10, 1.0)):
        keys.key_blocks["Brow"].value = value
        keys.key_blocks["Brow"].keyframe_insert("value", frame=frame)
        bar.location.x = value
        bar.keyframe_insert("location", index=0, frame=frame)
    bar["lid"] = 0.5
    driver = keys.key_blocks["Lid"].driver_add("value").driver
    driver.type = 'SCRIPTED'
    variable = driver.variables.new()
    variable.name = "lid"
    variable.targets[0].id = bar
    variable.targets[0].data_path = '["lid"]'
    driver.expression = "lid"
    settings = bar.tetdeform_morph
    settings.crossfade_tolerance = 0.0
    settings.inbetweens = 3
    settings.targets.add().shape_key = twist
    scene.activate(bar)
    return bar


def evaluation_output(obj):
    """What Blender prints while it evaluates obj over frames 1..20, the slider and the drivers
    changing (its C code writes to the file descriptors, through C's buffers, not sys.stdout)."""
    flush = ctypes.CDLL(None).fflush
    sys.stdout.flush()
    sys.stderr.flush()
    flush(None)
    saved = [os.dup(1), os.dup(2)]
    with tempfile.TemporaryFile() as capture:
        os.dup2(capture.fileno(), 1)
        os.dup2(capture.fileno(), 2)
        try:
            for frame in range(1, 21):
                bpy.context.scene.frame_set(frame)
                animation_io.evaluated_positions(bpy.context, obj)
        finally:
            flush(None)
            for fd, copy in zip((1, 2), saved):
                os.dup2(copy, fd)
                os.close(copy)
        capture.seek(0)
        return capture.read().decode(errors="replace")


def check_drivers_sound(obj, what):
    keys = obj.data.shape_keys
    broken = []
    for curve in keys.animation_data.drivers:
        try:
            keys.path_resolve(curve.data_path)
        except ValueError:
            broken.append(curve.data_path)
    check(not broken, f"{what}: every driver's key exists")
    output = evaluation_output(obj)
    check("invalid driver" not in output
          and all(curve.driver.is_valid for curve in keys.animation_data.drivers),
          f"{what}: no 'invalid driver' over frames 1..20, every driver valid")


def without_morph(state):
    """state without what Morph adds to it: the in-betweens and their drivers, the slider's
    property and F-curve (as snapshot() gives them)."""
    prefix = f'key_blocks["{NAME} '
    return {"keys": {k: v for k, v in state["keys"].items() if not k.startswith(f"{NAME} ")},
            "key curves": {p: v for p, v in state["key curves"].items()
                           if not p.startswith(prefix)},
            "drivers": {p: v for p, v in state["drivers"].items() if not p.startswith(prefix)},
            "object curves": {p: v for p, v in state["object curves"].items() if p != SLIDER},
            "properties": {k: v for k, v in state["properties"].items() if k != NAME},
            "modifiers": [m for m in state["modifiers"] if not m.startswith(NAME)]}


def morph_and_key(bar):
    bpy.ops.object.tetdeform_morph()
    check(len(animation_io.owned_keys(bar, NAME)) == 4, "Morph made 4 in-betweens")
    if animation_io.fcurves(bar) is None or animation_io.fcurves(bar).find(SLIDER) is None:
        for frame, value in ((1, 0.0), (20, 1.0)):
            bar[NAME] = value
            bar.keyframe_insert(SLIDER, frame=frame)


def clear_keeps_the_slider():
    print("clear morph: the in-betweens and their drivers go, the slider and the rest stay")
    bar = users_scene()
    own = snapshot(bar)
    morph_and_key(bar)
    keyed = snapshot(bar)
    check(keyed["object curves"][SLIDER] == (1.0, 0.0, 20.0, 1.0), "the slider is keyed")
    bpy.ops.object.tetdeform_morph_clear()
    check_drivers_sound(bar, "after Clear Morph")
    cleared = snapshot(bar)
    check(not animation_io.owned_keys(bar, NAME), "no in-between key is left")
    check(not any(p.startswith(f'key_blocks["{NAME}') for p in cleared["drivers"]),
          "and none of their drivers")
    check(without_morph(cleared) == own, "the object's own keys, drivers, keyframes and "
                                         "properties are as they were")
    check(NAME in bar.keys() and cleared["object curves"][SLIDER] == keyed["object curves"][SLIDER],
          "the slider and its keyframes stay (the default)")
    check(not bar.tetdeform_morph.has_stats, "the panel's figures are gone")
    return bar, own


def deleted_by_hand(bar, own):
    print("clear morph: an in-between deleted by hand leaves a broken driver; the button and "
          "Morph remove it")
    morph_and_key(bar)
    delete_key_by_hand(bar, f"{NAME} 002")
    orphans = animation_io.orphaned_curves(bar, NAME)
    check(len(orphans) == 1, "one driver is left of the deleted key (what the panel counts)")
    evaluation_output(bar)
    check(not orphans[0].driver.is_valid, "Blender finds it invalid")
    bpy.ops.object.tetdeform_morph_clean()
    check(not animation_io.orphaned_curves(bar, NAME), "Remove Broken Drivers removed it")
    check_drivers_sound(bar, "after Remove Broken Drivers")
    check(sorted(snapshot(bar)["drivers"]) == sorted(
        [f'key_blocks["{NAME} {j:03d}"].value' for j in (1, 3, 4)] + ['key_blocks["Lid"].value']),
        "the other in-betweens keep their drivers, the user's driver stays")
    # Morphing again with fewer in-betweens: no new key takes the deleted one's name (and so
    # its driver) over.
    delete_key_by_hand(bar, f"{NAME} 004")
    bar.tetdeform_morph.inbetweens = 2
    bpy.ops.object.tetdeform_morph()
    check_drivers_sound(bar, "after Morph again")
    check(len(animation_io.owned_keys(bar, NAME)) == 3
          and len(bar.data.shape_keys.animation_data.drivers) == 4,
          "Morph again with 2 in-betweens: 3 keys with 3 drivers (and the user's)")
    bar.tetdeform_morph.inbetweens = 3
    check(without_morph(snapshot(bar)) == own, "the object's own keys and animation stay")


def clear_bake_and_slider(bar, own):
    print("clear morph: with its bake; Remove Slider takes the slider and its keyframes")
    settings = bar.tetdeform_morph_bake
    settings.use_scene_range, settings.frame_start, settings.frame_end = False, 1, 20
    settings.output = 'KEYS'
    bpy.ops.object.tetdeform_morph_bake()
    prefix = morph_bake.bake_prefix(NAME)
    check(len(animation_io.owned_keys(bar, prefix)) == 20, "Bake Morph wrote 20 frame keys")
    bpy.ops.object.tetdeform_morph_clear(remove_slider=True)
    check_drivers_sound(bar, "after Clear Morph with its bake")
    check(not animation_io.owned_keys(bar, prefix) and not animation_io.owned_keys(bar, NAME),
          "the bake's frame keys and the in-betweens are gone")
    check(snapshot(bar) == own, "so are the slider and its keyframes: the object is as it was "
                                "before the morph")
    bpy.ops.object.tetdeform_morph_clear()
    check(snapshot(bar) == own, "clearing again changes nothing")
    bar.tetdeform_morph.name = " "
    expect_error(bpy.ops.object.tetdeform_morph_clear, "Give the morph a Name")


bar, own = clear_keeps_the_slider()
deleted_by_hand(bar, own)
clear_bake_and_slider(bar, own)
print("test_morph_clear: all passed")
