"""Renders issue 27's arm, bent 90 degrees and twisted 90 through a Voxel Cage of Resolution 16
(the panel's default before issue 27; 2 voxels across the arm, where facets show most), with
Smooth Surface off (the linear embedding) and on: Workbench, smooth shading, the studio light and
the horizontal reflection-check (zebra) matcap. Writes <out>/arm_cage_{linear,smooth}_{studio,
zebra}.png and prints the figures of what is shown.
    blender -b --factory-startup --python-exit-code 1 --python scripts/render_surfaces.py --
        --repo . --out docs/images   (BLENDER_USER_SCRIPTS naming the add-on, as the tests do)"""
import argparse
import os
import sys

import bpy
from mathutils import Vector

args = argparse.ArgumentParser()
args.add_argument("--repo", default=".")
args.add_argument("--out", default="out")
options = args.parse_args(sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else [])
sys.path.insert(0, os.path.join(os.path.abspath(options.repo), "tests", "blender"))
import support  # noqa: E402  (the add-on of this repository, and the demo's builders)
import surfaces  # noqa: E402


def camera(scene):
    cam = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    scene.collection.objects.link(cam)
    cam.location = (1.2, -6.5, 0.4)
    cam.rotation_euler = (Vector((0.9, 0.0, 0.2)) - cam.location).to_track_quat(
        '-Z', 'Y').to_euler()
    cam.data.lens = 50
    scene.camera = cam


def render(scene, path, light, matcap=None):
    shading = scene.display.shading
    shading.light = light
    if matcap:
        shading.studio_light = matcap
    shading.color_type = 'SINGLE'
    shading.single_color = (0.8, 0.8, 0.8)
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True)


def main():
    support.scene.clear_scene()
    bpy.context.view_layer.update()
    scene = bpy.context.scene
    scene.render.engine = 'BLENDER_WORKBENCH'
    scene.render.resolution_x, scene.render.resolution_y = 900, 700
    scene.render.image_settings.file_format = 'PNG'
    camera(scene)
    arm, empty, anchors, handle, _bend = surfaces.arm_scene(support.scene, cage_resolution=16)
    empty.hide_render = True
    rest = support.positions(arm)
    os.makedirs(options.out, exist_ok=True)
    for smooth in (False, True):
        arm.tetdeform.smooth_surface = smooth
        support.scene.solve(arm)
        label = "smooth" if smooth else "linear"
        figures = surfaces.figures(arm, rest, anchors, handle)
        print(f"render_surfaces: {label}: " + ", ".join(f"{k} {v:.2f}" for k, v in
                                                       figures.items()))
        render(scene, os.path.join(options.out, f"arm_cage_{label}_studio.png"), 'STUDIO')
        render(scene, os.path.join(options.out, f"arm_cage_{label}_zebra.png"), 'MATCAP',
               "reflection_check_horizontal.exr")


main()
