"""Issue 27's surface figures in Blender, at the add-on's defaults: the arm, the 50.9k-vertex UV
sphere and the subdivided Suzanne in the default Voxel Cage, and the arm in a Cage Object (an
8-sided prism), with Smooth Surface off and on (the crease figure on the evaluated mesh, the
handle error there, the solve's seconds), and the arm bound as a Mesh (the dent figure). One
JSON line a case appended to --out.
    blender -b --factory-startup --python-exit-code 1 --python scripts/bench_surfaces.py --
        --repo . --out bench/results/surfaces.jsonl [--scenes arm sphere ... mesh]"""
import argparse
import json
import os
import sys
import time

import bpy
import numpy as np

args = argparse.ArgumentParser()
args.add_argument("--repo", default=".")
args.add_argument("--out", default="bench/results/surfaces.jsonl")
args.add_argument("--scenes", nargs="*",
                  default=["arm", "sphere", "suzanne", "arm_cage_object", "mesh"])
options = args.parse_args(sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else [])
sys.path.insert(0, os.path.join(os.path.abspath(options.repo), "tests", "blender"))
import support  # noqa: E402
import surfaces  # noqa: E402

def arm_in_cage_object(scene):
    """The arm bound in a Cage Object: a low-poly tube around it (8 around, 12 rings, radius
    0.4, 4.4 long), as an animator would draw one."""
    V, F = surfaces.surface_figures.arm(around=8, rings=12, radius=0.4, length=4.4)
    cage = surfaces.mesh_object("Arm Cage", V, F)
    return surfaces.arm_scene(scene, mode='CAGE_OBJECT', cage_object=cage)


BUILDERS = {"arm": surfaces.arm_scene, "sphere": surfaces.sphere_scene,
            "suzanne": surfaces.suzanne_scene, "arm_cage_object": arm_in_cage_object}


def fresh():
    support.scene.clear_scene()
    bpy.context.view_layer.update()


def timed_solve(obj, **settings):
    started = time.perf_counter()
    support.scene.solve(obj, **settings)
    return time.perf_counter() - started


def case(name, built, rest, label, seconds):
    obj, s = built.obj, built.obj.tetdeform
    now = surfaces.shown(obj)
    row = {"case": f"{name}_{label}", "vertices": len(rest),
           "tets": support.helpers.bind_summary(obj)[1], "seconds": round(seconds, 3),
           "iterations": s.stat_iterations, "status": s.stat_status, "inverted": s.stat_inverted,
           "shown_handle_error": float(np.abs(now[built.handle] - surfaces.moved(
               rest, built.handle, built.transform)).max()),
           "volume_ratio": round(s.stat_volume_ratio, 5), "blender": bpy.app.version_string}
    row.update({k: round(v, 3) for k, v in
                surfaces.figures(obj, rest, built.anchors, built.handle).items()})
    print("bench_surfaces:", json.dumps(row))
    with open(options.out, "a") as out:
        out.write(json.dumps(row) + "\n")


def cage_scene(name):
    fresh()
    built = BUILDERS[name](support.scene)
    rest = support.positions(built.obj)
    for smooth in (False, True):
        built.obj.tetdeform.smooth_surface = smooth
        case(name, built, rest, "smooth" if smooth else "linear", timed_solve(built.obj))


def mesh_scene():
    fresh()
    built = surfaces.arm_scene(support.scene, mode='TETRAHEDRALIZE')
    rest = support.positions(built.obj)
    for stiffness, label in ((0.0, "mesh_pure_lsd"),
                             (built.obj.tetdeform.volume_stiffness, "mesh_default")):
        case("arm", built, rest, label, timed_solve(built.obj, volume_stiffness=stiffness))


for scene_name in options.scenes:
    if scene_name == "mesh":
        mesh_scene()
    else:
        cage_scene(scene_name)
