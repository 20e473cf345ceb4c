"""Issue 27: the arm bent and twisted through the default Voxel Cage shows a smooth surface
(Smooth Surface on), measured on the evaluated mesh: no creases along the cage's tets (the
crease figure), the handle and the anchors met where they show, flip-free, the volume kept;
Smooth Surface off is the linear (faceted) embedding; Bake to keys plays the same smooth surface
on every frame; a Morph of the cage bind shows it at every slider value and meets its shape."""
import os
import sys

import bpy
import numpy as np
from mathutils import Matrix

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import support  # noqa: E402
import surfaces  # noqa: E402
from support import addon, check, positions, scene  # noqa: E402


def show_result(arm):
    for block in arm.data.shape_keys.key_blocks[1:]:
        block.value = 1.0 if block.name == arm.tetdeform.result_shape_key else 0.0


def smooth_and_linear():
    print("smooth surface: the arm through the default Voxel Cage, Smooth Surface on and off")
    scene.clear_scene()
    bpy.context.view_layer.update()
    arm, empty, anchors, handle, bend = surfaces.arm_scene(scene)
    check(arm.tetdeform.smooth_surface, "the default: Smooth Surface on")
    rest = positions(arm)
    F = surfaces.triangles(arm)
    results = {}
    for smooth in (False, True):
        arm.tetdeform.smooth_surface = smooth
        scene.solve(arm)
        support.check_solved(arm, rest, volume_tolerance=0.01)
        show_result(arm)
        now = surfaces.shown(arm)
        figures = surfaces.figures(arm, rest, anchors, handle)
        results[smooth] = figures
        label = "smooth" if smooth else "linear"
        print(f"  {label}: crease figure {figures['crease']:.2f} (p99 {figures['across']:.1f} "
              f"across cage faces, {figures['inside']:.1f} inside), dent p99 "
              f"{figures['dent']:.1f}")
        check(np.abs(now[handle] - surfaces.moved(rest, handle, bend)).max() < 1e-6,
              f"{label}: the shown hand is where the Empty puts it")
        check(np.abs(now[anchors] - rest[anchors]).max() < 1e-6,
              f"{label}: the shown anchors stay")
        volume = (surfaces.surface_figures.enclosed_volume(now, F)
                  / surfaces.surface_figures.enclosed_volume(rest, F))
        check(abs(volume - 1) < 0.01, f"{label}: the shown volume {volume:.4f} within 1%")
    check(results[False]["crease"] > 6.0, "Smooth Surface off creases along the cage's tets")
    check(results[True]["crease"] <= 2.0, "Smooth Surface on: crease figure <= 2")
    check(results[True]["across"] < 0.5 * results[False]["across"],
          "the p99 dihedral change across cage faces less than half the linear one")
    return arm, empty, anchors, handle, bend, rest


def bake_plays_the_smooth_surface(arm, empty, anchors, handle, bend, rest):
    print("smooth surface: Bake to keys, played back")
    end = empty.matrix_world.copy()
    start = Matrix(np.linalg.inv(bend).tolist()) @ end
    frames = (1, 2, 3)
    bpy.context.scene.frame_start, bpy.context.scene.frame_end = frames[0], frames[-1]
    for frame, matrix in zip(frames, (start, start.lerp(end, 0.5), end)):
        empty.matrix_world = matrix
        empty.keyframe_insert("location", frame=frame)
        empty.keyframe_insert("rotation_euler", frame=frame)
    arm.data.shape_keys.key_blocks[arm.tetdeform.result_shape_key].value = 0.0  # the bake's own
    arm.tetdeform_bake.output = 'KEYS'
    scene.activate(arm)
    bpy.ops.object.tetdeform_bake()
    check(arm.tetdeform_bake.stat_inverted == 0, "0 inverted tets over the bake")
    bpy.context.scene.frame_set(frames[-1])
    figures = surfaces.figures(arm, rest, anchors, handle)
    now = addon.animation_io.evaluated_positions(bpy.context, arm)
    check(np.abs(now[handle] - surfaces.moved(rest, handle, bend)).max() < 1e-6,
          "the last frame shows the hand on its target")
    check(figures["crease"] <= 2.0, f"the last frame's crease figure {figures['crease']:.2f} <= 2")


def morph_shows_the_smooth_surface(arm, rest):
    print("smooth surface: a Morph of the cage bind to a twist, the slider scrubbed")
    scene.activate(arm)
    bpy.ops.object.tetdeform_bake_clear()  # its keys play on every frame: the morph alone
    arm.data.shape_keys.key_blocks[arm.tetdeform.result_shape_key].value = 0.0
    check(np.abs(surfaces.shown(arm) - rest).max() < 1e-6, "the arm shows its rest")
    twist = scene.simple_deform_key(arm, 'TWIST', 120.0)
    shape = positions(arm, twist)
    settings = arm.tetdeform_morph
    settings.targets.add().shape_key = twist
    settings.inbetweens = 3
    scene.activate(arm)
    bpy.ops.object.tetdeform_morph()
    F = surfaces.triangles(arm)
    _kind, _mesh, embedding, _count = support.helpers.load_bind(arm)
    nothing = np.zeros(0, dtype=np.int64)
    for value in (0.25, 0.5, 0.75, 1.0):
        arm[settings.name] = value
        arm.update_tag()
        now = surfaces.shown(arm)
        ratio, across, _inside = surfaces.surface_figures.crease_figure(
            rest, now, F, nothing, embedding.tet, nothing)
        check(ratio <= 2.0, f"slider {value}: crease figure {ratio:.2f} <= 2 (p99 {across:.1f} "
                            "across cage faces)")
    check(np.abs(now - shape).max() < 1e-5, "at 1 the slider shows the twist itself")


def main():
    arm, empty, anchors, handle, bend, rest = smooth_and_linear()
    bake_plays_the_smooth_surface(arm, empty, anchors, handle, bend, rest)
    morph_shows_the_smooth_surface(arm, rest)
    print("test_smooth_surface: all passed")


main()
