"""The TetDeform demo, run headless by scripts/demo.sh:

    blender -b --factory-startup --python-exit-code 1 --python scripts/demo_scene.py -- --out out

A bar (bound as a mesh: filled with tets) is bent a quarter circle by an Empty, and Suzanne (open
and non-manifold: bound in a voxel cage) turns an ear up. A third bar morphs from Basis to a
150 degree Simple Deform twist, its Morph slider keyed over frames 1-48. Writes out/demo.blend
with the result shape keys and the playing morph, Workbench renders of the rest and deformed
shapes, of the distortion, and a filmstrip of the morph's in-betweens next to the linear blend
(morph_filmstrip.png), and prints the solver's figures. The scene builders are also used by tests/blender.
"""
import argparse
import json
import math
import os
import sys

import addon_utils
import bpy
import numpy as np
from mathutils import Matrix, Vector

# Slender enough that LSD keeps the volume within 1% through a quarter-circle bend.
BAR_CELLS = (4, 4, 24)
BAR_SIZE = (1.0, 1.0, 6.0)
# The morph demo's twist: far enough that a linear blend visibly pinches the bar.
MORPH_TWIST_DEGREES = 150
FILMSTRIP_T = (0.0, 0.25, 0.5, 0.75, 1.0)


def script_args():
    """The arguments after Blender's own `--`."""
    return sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []


def append_rows(path, rows):
    """Appends rows (dicts) to the JSON-lines file at path, making its folder if needed."""
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with open(path, "a") as f:
        for row in rows:
            f.write(json.dumps(row) + "\n")


def enable_addon():
    """Enables the add-on found on BLENDER_USER_SCRIPTS (the repository's addon/tetdeform)."""
    def fail(error):
        raise RuntimeError(f"enabling tetdeform failed: {error}")
    module = addon_utils.enable("tetdeform", default_set=True, handle_error=fail)
    if module is None or not hasattr(bpy.types.Object, "tetdeform"):
        raise RuntimeError("the tetdeform add-on was not found: set BLENDER_USER_SCRIPTS to a "
                           "folder with addons/tetdeform")
    return module


def fcurves(id_data):
    """The F-curves animating id_data whatever the Blender (slotted actions on 4.4+): the
    add-on's own reader, so it is importable once enable_addon has run."""
    from tetdeform import animation_io
    return animation_io.fcurves(id_data)


def evaluated_positions(obj):
    """(#V, 3) positions of obj as evaluated (keys, drivers): the add-on's reader."""
    from tetdeform import animation_io
    return animation_io.evaluated_positions(bpy.context, obj)


def clear_scene():
    for obj in list(bpy.data.objects):
        bpy.data.objects.remove(obj)


def activate(obj):
    for other in bpy.context.view_layer.objects:
        other.select_set(False)
    obj.select_set(True)
    bpy.context.view_layer.objects.active = obj


def vertex_group(obj, name, keep):
    """A vertex group of the vertices whose object-space position passes keep(co)."""
    group = obj.vertex_groups.new(name=name)
    group.add([v.index for v in obj.data.vertices if keep(v.co)], 1.0, 'REPLACE')
    return group


def add_handle(obj, group_name):
    """A handle for the group through the add-on's operator; returns its new control Empty."""
    activate(obj)
    obj.vertex_groups.active_index = obj.vertex_groups[group_name].index
    bpy.ops.object.tetdeform_handle_add(create_empty=True)
    return obj.tetdeform.handles[-1].control


def bind(obj, mode, **settings):
    activate(obj)
    obj.tetdeform.bind_mode = mode
    for name, value in settings.items():
        setattr(obj.tetdeform, name, value)
    bpy.ops.object.tetdeform_bind()


def solve(obj, **settings):
    activate(obj)
    for name, value in settings.items():
        setattr(obj.tetdeform, name, value)
    bpy.ops.object.tetdeform_solve()


def bar_bend_matrix(obj, degrees):
    """World matrix that carries the bar's top centre along a circular bend of the centreline
    (length kept) and turns the top face with it."""
    angle = math.radians(degrees)
    if angle == 0:
        end = Vector((0.0, 0.0, BAR_SIZE[2]))
    else:
        radius = BAR_SIZE[2] / angle
        end = Vector((radius * (1 - math.cos(angle)), 0.0, radius * math.sin(angle)))
    return obj.matrix_world @ Matrix.Translation(end) @ Matrix.Rotation(angle, 4, 'Y')


def bar_scene(location=(0.0, 0.0, 0.0), degrees=90.0):
    """A bar anchored at the bottom whose top follows an Empty bent by `degrees`."""
    bpy.ops.mesh.tetdeform_bar_add(cells=BAR_CELLS, size=BAR_SIZE)
    bar = bpy.context.active_object
    bar.location = location
    bpy.context.view_layer.update()
    vertex_group(bar, "Bottom", lambda co: co.z < 1e-4)
    vertex_group(bar, "Top", lambda co: co.z > BAR_SIZE[2] - 1e-4)
    bind(bar, 'TETRAHEDRALIZE', quality=2.0, max_volume=0.0005)
    bar.tetdeform.anchor_group = "Bottom"
    empty = add_handle(bar, "Top")
    empty.matrix_world = bar_bend_matrix(bar, degrees)
    return bar, empty


def key_bend(bar, empty, frames, degrees=90.0):
    """Keys the Empty on each of the frames (a list) along the bend, from rest on the first
    frame to `degrees` on the last: an animation for Bake Handles."""
    for number, frame in enumerate(frames):
        empty.matrix_world = bar_bend_matrix(bar, degrees * number / max(len(frames) - 1, 1))
        empty.keyframe_insert("location", frame=frame)
        empty.keyframe_insert("rotation_euler", frame=frame)


def simple_deform_key(obj, method, degrees, axis='Z'):
    """A shape key made by Blender's Simple Deform modifier (TWIST, BEND, ...) applied as a
    shape key (named after the method, value 0); returns its name."""
    activate(obj)
    modifier = obj.modifiers.new(method.title(), 'SIMPLE_DEFORM')
    modifier.deform_method, modifier.deform_axis = method, axis
    modifier.angle = math.radians(degrees)
    # Applying frees the modifier (its name must be read before) and appends the key, named
    # after it, or with a suffix when a key of that name exists.
    bpy.ops.object.modifier_apply_as_shapekey(modifier=modifier.name)
    key = obj.data.shape_keys.key_blocks[-1]
    key.value = 0.0
    return key.name


def morph_scene(location=(0.0, 0.0, 0.0), degrees=MORPH_TWIST_DEGREES, inbetweens=7,
                frames=(1, 48)):
    """A bar morphed from Basis to a Simple Deform twist, its slider keyed from 0 on the first
    to 1 on the last of `frames`: it plays."""
    bpy.ops.mesh.tetdeform_bar_add(cells=BAR_CELLS, size=BAR_SIZE)
    bar = bpy.context.active_object
    bar.name = "Morph Bar"
    bar.location = location
    bpy.context.view_layer.update()
    bind(bar, 'TETRAHEDRALIZE', quality=2.0, max_volume=0.0005)
    twist = simple_deform_key(bar, 'TWIST', degrees)
    settings = bar.tetdeform_morph
    settings.targets.add().shape_key = twist
    settings.inbetweens = inbetweens
    activate(bar)
    bpy.ops.object.tetdeform_morph()
    name = settings.name
    for frame, value in zip(frames, (0.0, 1.0)):
        bar[name] = value
        bar.keyframe_insert(f'["{name}"]', frame=frame)
    for point in fcurves(bar)[0].keyframe_points:
        point.interpolation = 'LINEAR'
    return bar, twist


def suzanne_scene(location=(0.0, 0.0, 0.0), scale=1.0):
    """Suzanne in a voxel cage: the chin is anchored and the left ear turns up."""
    bpy.ops.mesh.primitive_monkey_add(location=location)
    suzanne = bpy.context.active_object
    suzanne.scale = (scale, scale, scale)
    bpy.context.view_layer.update()
    vertex_group(suzanne, "Chin", lambda co: co.z < -0.5)
    vertex_group(suzanne, "Ear", lambda co: co.x > 0.9)
    bind(suzanne, 'VOXEL_CAGE', cage_resolution=16)
    suzanne.tetdeform.anchor_group = "Chin"
    empty = add_handle(suzanne, "Ear")
    pivot = suzanne.matrix_world @ Vector((0.7, 0.0, 0.2))
    turn = (Matrix.Translation(pivot) @ Matrix.Rotation(math.radians(-45), 4, 'Y')
            @ Matrix.Translation(-pivot))
    empty.matrix_world = turn @ empty.matrix_world
    return suzanne, empty


def stats_dict(obj):
    s = obj.tetdeform
    return {"status": s.stat_status, "iterations": s.stat_iterations, "seconds": s.stat_seconds,
            "volume_ratio": s.stat_volume_ratio, "stretch": s.stat_stretch,
            "min_det": s.stat_min_det, "inverted": s.stat_inverted,
            "handle_error": s.stat_handle_error}


def stats_line(obj):
    s = obj.tetdeform
    return (f"{obj.name:8s} {s.stat_status:10s} iterations {s.stat_iterations:3d}  "
            f"time {s.stat_seconds:6.3f} s  volume ratio {s.stat_volume_ratio:.5f}  "
            f"stretch {s.stat_stretch:.5f}  min det J {s.stat_min_det:.4f}  "
            f"inverted {s.stat_inverted}  handle error {s.stat_handle_error:.2e}")


# --- rendering ----------------------------------------------------------------------------

def setup_render(scene, resolution=(1280, 720)):
    scene.render.engine = 'BLENDER_WORKBENCH'
    scene.render.resolution_x, scene.render.resolution_y = resolution
    scene.render.resolution_percentage = 100
    scene.render.image_settings.file_format = 'PNG'
    scene.display.shading.light = 'STUDIO'
    scene.display.shading.show_cavity = True
    scene.display.shading.show_object_outline = True
    camera = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    scene.collection.objects.link(camera)
    camera.location = (0.8, -14.0, 5.0)
    look = Vector((0.8, 0.0, 2.8)) - camera.location
    camera.rotation_euler = look.to_track_quat('-Z', 'Y').to_euler()
    camera.data.lens = 38
    scene.camera = camera


def show_results(objects, on):
    for obj in objects:
        key = obj.data.shape_keys.key_blocks[obj.tetdeform.result_shape_key]
        key.value = 1.0 if on else 0.0


def render(scene, path, color_type):
    scene.display.shading.color_type = color_type
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True)


def render_filmstrip(bar, twist, path):
    """LSD in-betweens of the morph bar (top row) next to the linear blend of Basis and the
    twist key (bottom row) at t = FILMSTRIP_T, rendered with Workbench in a scene of its own."""
    keys = bar.data.shape_keys.key_blocks
    basis = shape_positions(keys["Basis"])
    target = shape_positions(keys[twist])
    # What the keyed slider shows at t (its in-betweens' crossfade), on the frame it has t.
    name = bar.tetdeform_morph.name
    curve = next(c for c in fcurves(bar) if c.data_path == f'["{name}"]')
    first, last = curve.keyframe_points[0].co[0], curve.keyframe_points[-1].co[0]
    film = bpy.data.scenes.new("Filmstrip")
    for column, t in enumerate(FILMSTRIP_T):
        frame = first + t * (last - first)
        bpy.context.scene.frame_set(int(frame), subframe=frame - int(frame))
        lsd = evaluated_positions(bar)
        for row, points in enumerate((lsd, (1 - t) * basis + t * target)):
            copy = bpy.data.objects.new(f"Filmstrip {row} {column}", bar.data.copy())
            copy.shape_key_clear()
            copy.data.vertices.foreach_set("co", points.astype(np.float32).ravel())
            copy.data.update()
            copy.location = (column * 2.6, 0.0, -row * 7.6)
            copy.color = (0.85, 0.55, 0.3, 1.0) if row == 0 else (0.55, 0.6, 0.7, 1.0)
            film.collection.objects.link(copy)
    setup_render(film, resolution=(1300, 1200))
    film.display.shading.color_type = 'OBJECT'
    camera = film.camera
    camera.data.type = 'ORTHO'
    camera.data.ortho_scale = 16.5
    camera.location = (5.2, -30.0, 1.5)  # looking 4 degrees down at the rows centred on z = -0.6
    camera.rotation_euler = (math.radians(86), 0.0, 0.0)
    film.render.filepath = path
    bpy.ops.render.render(write_still=True, scene=film.name)
    for obj in list(film.collection.objects):
        data = obj.data
        bpy.data.objects.remove(obj)
        if isinstance(data, bpy.types.Mesh):
            bpy.data.meshes.remove(data)
    bpy.data.scenes.remove(film)


def shape_positions(key):
    co = np.empty(len(key.data) * 3, dtype=np.float64)
    key.data.foreach_get("co", co)
    return co.reshape(-1, 3)


def main():
    parser = argparse.ArgumentParser(prog="demo_scene.py")
    parser.add_argument("--out", default="out")
    out = os.path.abspath(parser.parse_args(script_args()).out)
    os.makedirs(out, exist_ok=True)

    helpers = enable_addon().helpers
    clear_scene()
    bar, _ = bar_scene(location=(-3.0, 0.0, 0.0))
    suzanne, _ = suzanne_scene(location=(3.8, 0.0, 2.2), scale=1.6)
    for obj in (bar, suzanne):
        solve(obj, use_heat_map=True)
        obj.data.color_attributes.active_color = obj.data.color_attributes["TetDeform Distortion"]
    morph_bar, twist = morph_scene(location=(-7.0, 0.0, 0.0))
    morph_bar.hide_render = True  # not in the solve renders; plays in demo.blend (frames 1-48)

    print("\nTetDeform demo")
    report = {}
    for obj in (bar, suzanne):
        kind, tets, count = helpers.bind_summary(obj)
        print(f"  {obj.name}: {count} vertices bound as {kind}, {tets} tets")
        print("  " + stats_line(obj))
        report[obj.name] = dict(stats_dict(obj), bind=kind, tets=tets, vertices=count)
    with open(os.path.join(out, "stats.json"), "w") as f:
        json.dump(report, f, indent=2)

    scene = bpy.context.scene
    setup_render(scene)
    show_results((bar, suzanne), on=False)
    render(scene, os.path.join(out, "rest.png"), 'OBJECT')
    show_results((bar, suzanne), on=True)
    render(scene, os.path.join(out, "deformed.png"), 'OBJECT')
    render(scene, os.path.join(out, "distortion.png"), 'VERTEX')
    scene.display.shading.color_type = 'OBJECT'
    render_filmstrip(morph_bar, twist, os.path.join(out, "morph_filmstrip.png"))
    s = morph_bar.tetdeform_morph
    print(f"  {morph_bar.name}: morph Basis -> {MORPH_TWIST_DEGREES} degree twist, "
          f"{s.stat_samples} samples in {s.stat_seconds:.2f} s, min det J {s.stat_min_det:.4f}, "
          f"{s.stat_inverted} inverted; slider '{s.name}' keyed over frames 1-48")
    report[morph_bar.name] = {"samples": s.stat_samples, "seconds": s.stat_seconds,
                              "min_det": s.stat_min_det, "inverted": s.stat_inverted}
    with open(os.path.join(out, "stats.json"), "w") as f:
        json.dump(report, f, indent=2)
    morph_bar.hide_render = False
    scene.frame_start, scene.frame_end = 1, 48
    bpy.context.preferences.filepaths.save_version = 0  # no demo.blend1 backups
    bpy.ops.wm.save_as_mainfile(filepath=os.path.join(out, "demo.blend"))
    print(f"  wrote {out}/: demo.blend, rest.png, deformed.png, distortion.png, "
          "morph_filmstrip.png, stats.json")


if __name__ == "__main__":
    main()
