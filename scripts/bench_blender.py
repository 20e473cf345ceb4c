"""Blender benchmarks of the add-on, run headless by scripts/bench.sh:

    blender -b --factory-startup --python-exit-code 1 --python scripts/bench_blender.py -- \
        --out bench/results/apps.jsonl [--repeats 3]

bake_100_frames: a ~100k-vertex sphere bound in a voxel cage of ~5k tets, the bottom cap
anchored and the top cap keyed on an Empty that swings and turns over 100 frames; Bake Handles
to a point cache and to shape keys, Blender's write-back included. Appends one JSON line per
output (the median of the repeats) to --out.
"""
import argparse
import json
import math
import os
import resource
import statistics
import sys
import tempfile
import time

import bpy
from mathutils import Matrix, Vector

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import demo_scene as scene  # noqa: E402

FRAMES = 100
GOAL_SECONDS = 10.0


def sphere_scene(segments, rings, resolution):
    scene.clear_scene()
    bpy.ops.mesh.primitive_uv_sphere_add(segments=segments, ring_count=rings, radius=1.0)
    sphere = bpy.context.active_object
    sphere.name = "Sphere"
    scene.vertex_group(sphere, "Bottom", lambda co: co.z < -0.8)
    scene.vertex_group(sphere, "Top", lambda co: co.z > 0.8)
    scene.bind(sphere, 'VOXEL_CAGE', cage_resolution=resolution)
    sphere.tetdeform.anchor_group = "Bottom"
    empty = scene.add_handle(sphere, "Top")
    rest = empty.matrix_world.copy()
    pivot = Vector((0.0, 0.0, 0.0))
    for frame in range(1, FRAMES + 1):
        s = (frame - 1) / (FRAMES - 1)
        swing = (Matrix.Translation(pivot) @ Matrix.Rotation(math.radians(35 * s), 4, 'Y')
                 @ Matrix.Translation(-pivot))
        twist = Matrix.Rotation(math.radians(60 * math.sin(math.pi * s)), 4, 'Z')
        empty.matrix_world = swing @ rest @ twist
        empty.keyframe_insert("location", frame=frame)
        empty.keyframe_insert("rotation_euler", frame=frame)
    bpy.context.scene.frame_start, bpy.context.scene.frame_end = 1, FRAMES
    return sphere


def bake_once(sphere, output, folder):
    settings = sphere.tetdeform_bake
    settings.output = output
    settings.cache_file = os.path.join(folder, "sphere.pc2")
    scene.activate(sphere)
    start = time.perf_counter()
    bpy.ops.object.tetdeform_bake()
    seconds = time.perf_counter() - start
    return {"seconds": seconds, "solve_seconds": settings.stat_solve_seconds,
            "write_seconds": settings.stat_write_seconds, "iterations": settings.stat_iterations,
            "min_det": settings.stat_min_det, "inverted": settings.stat_inverted,
            "frames": settings.stat_frames}


def main():
    parser = argparse.ArgumentParser(prog="bench_blender.py")
    parser.add_argument("--out", default="bench/results/apps.jsonl")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--segments", type=int, default=400)
    parser.add_argument("--rings", type=int, default=250)
    parser.add_argument("--resolution", type=int, default=8)
    options = parser.parse_args(scene.script_args())
    helpers = scene.enable_addon().helpers
    folder = tempfile.mkdtemp(prefix="tetdeform_bench_")
    sphere = sphere_scene(options.segments, options.rings, options.resolution)
    _kind, tets, vertices = helpers.bind_summary(sphere)
    rows = []
    for output in ('POINT_CACHE', 'KEYS'):
        runs = [bake_once(sphere, output, folder) for _ in range(options.repeats)]
        median = {key: statistics.median(run[key] for run in runs) for key in runs[0]}
        row = {"case": "blender_bake_100_frames", "output": output.lower(), "frames": FRAMES,
               "tets": tets, "vertices": vertices, "bind": "voxel cage", "metric": "lsd",
               "repeats": options.repeats, **median,
               "seconds_per_frame": median["seconds"] / FRAMES,
               "runs_seconds": [round(run["seconds"], 3) for run in runs],
               "target_seconds": GOAL_SECONDS,
               "meets_target": "yes" if median["seconds"] <= GOAL_SECONDS else "no",
               "blender": bpy.app.version_string,
               "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}
        rows.append(row)
        print(json.dumps(row))
    scene.append_rows(options.out, rows)


if __name__ == "__main__":
    main()
