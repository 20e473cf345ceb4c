"""Volume Stiffness and Scale Region in the Solve and Anchors & Handles panels (issue 8): a bar
stretched 37.5% keeps its volume with the volume term where plain LSD widens it, and so does a
bar pulled 25% with the panel's default (issue 19); ARAP ignores the term; a region painted
with a vertex group grows by its Scale (Fig. 5) while the rest keeps its volume; all flip-free,
written as the result key."""
import os
import sys

import bpy
import numpy as np
from mathutils import Matrix

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import support  # noqa: E402
from support import addon, check, expect_error, gathering, positions, scene  # noqa: E402


def bar(name):
    bpy.ops.mesh.tetdeform_bar_add(cells=(4, 4, 16), size=(1.0, 1.0, 4.0))
    obj = bpy.context.active_object
    obj.name = name
    scene.vertex_group(obj, "Bottom", lambda co: co.z < 1e-4)
    scene.vertex_group(obj, "Top", lambda co: co.z > 4 - 1e-4)
    scene.bind(obj, 'TETRAHEDRALIZE', quality=2.0, max_volume=0.0005)
    obj.tetdeform.anchor_group = "Bottom"
    return obj


def volume_stiffness():
    print("volume: a bar stretched 37.5% keeps its volume with Volume Stiffness 10")
    scene.clear_scene()
    obj = bar("Stretch")
    rest = positions(obj)
    empty = scene.add_handle(obj, "Top")
    empty.matrix_world = Matrix.Translation((0.0, 0.0, 1.5)) @ empty.matrix_world
    ratios = {}
    for stiffness in (0.0, 10.0):
        scene.solve(obj, volume_stiffness=stiffness)
        support.check_solved(obj, rest)
        ratios[stiffness] = obj.tetdeform.stat_volume_ratio
    print(f"  volume ratio: LSD {ratios[0.0]:.3f}, with the volume term {ratios[10.0]:.3f}")
    check(ratios[0.0] > 1.5, "plain LSD widens the stretched bar (Poisson ratio -1/2)")
    check(abs(ratios[10.0] - 1.0) < 0.03, "Volume Stiffness 10 keeps it within 3%")
    results = []
    for stiffness in (10.0, 0.0):
        scene.solve(obj, metric='ARAP', volume_stiffness=stiffness)
        support.check_solved(obj, rest)
        results.append(positions(obj, "TetDeform"))
    check(np.abs(results[0] - results[1]).max() < 1e-9,
          "ARAP ignores Volume Stiffness (the panel greys it out) instead of refusing to solve")
    obj.tetdeform.metric = 'LSD'


def default_keeps_volume():
    print("volume: with the panel's default a bar pulled 25% keeps its volume (issue 19); the "
          "Pure LSD button gives the paper's LSD")
    scene.clear_scene()
    obj = bar("Pull")
    rest = positions(obj)
    empty = scene.add_handle(obj, "Top")
    empty.matrix_world = Matrix.Translation((0.0, 0.0, 1.0)) @ empty.matrix_world
    settings = obj.tetdeform
    settings.property_unset("volume_stiffness")
    check(settings.volume_stiffness == addon.DEFAULT_VOLUME_STIFFNESS,
          f"the default is td.DEFAULT_VOLUME_STIFFNESS ({settings.volume_stiffness:g})")
    scene.solve(obj)
    support.check_solved(obj, rest, volume_tolerance=0.02)
    kept = settings.stat_volume_ratio
    bpy.ops.wm.context_set_float(data_path="active_object.tetdeform.volume_stiffness", value=0.0)
    scene.solve(obj)
    support.check_solved(obj, rest)
    print(f"  volume ratio: default {kept:.3f}, paper's LSD {settings.stat_volume_ratio:.3f}")
    check(settings.volume_stiffness == 0.0 and settings.stat_volume_ratio > 1.3,
          "the Pure LSD button's 0 is the paper's LSD, which widens the pulled bar")


def region_volumes(obj, weights):
    """(region volume ratio, rest volume ratio) of the result key: tets all of whose vertices
    have weight 1, and weight 0."""
    problem = gathering.gather(obj)
    mesh = problem.mesh
    on_tets = addon.regions.tet_vertex_weights(mesh, weights)[mesh.tets]
    # The key holds the surface only: the same solve again gives the whole tet state.
    result = problem.solve()
    X = result.positions
    surface = support.results.result_object_points(obj, result)
    check(np.abs(surface - positions(obj, "TetDeform")).max() < 1e-5,
          "the key is that solve's surface")

    def volume(P, tets):
        a, b, c, d = (P[tets[:, k]] for k in range(4))
        return np.einsum("ij,ij->i", np.cross(b - a, c - a), d - a).sum() / 6.0

    region, rest = mesh.tets[(on_tets == 1).all(axis=1)], mesh.tets[(on_tets == 0).all(axis=1)]
    return volume(X, region) / volume(mesh.vertices, region), \
        volume(X, rest) / volume(mesh.vertices, rest)


def scale_region():
    print("volume: a Scale Region grows by 1.5 (Fig. 5), the rest keeps its volume")
    scene.clear_scene()
    obj = bar("Region")
    rest = positions(obj)
    group = scene.vertex_group(obj, "Middle", lambda co: 1.5 - 1e-4 < co.z < 2.5 + 1e-4)
    weights = np.zeros(len(rest))
    weights[[v.index for v in obj.data.vertices if 1.5 - 1e-4 < v.co.z < 2.5 + 1e-4]] = 1.0
    settings = obj.tetdeform
    settings.scale_group = group.name
    for scale, stiffness in (((1.5, 1.5, 1.5), 10.0), ((1.5, 1.0, 1.0), 10.0)):
        settings.scale_factors = scale
        scene.solve(obj, volume_stiffness=stiffness)
        support.check_solved(obj, rest)
        region, others = region_volumes(obj, weights)
        target = float(np.prod(scale))
        print(f"  scale {scale}: region volume {region:.3f} (det U {target:.3f}), rest {others:.4f}")
        check(abs(region / target - 1) < 0.05, "the region's volume is within 5% of det U")
        check(abs(others - 1) < 0.02, "the rest is within 2% of its rest volume")
    result = positions(obj, "TetDeform")
    middle = np.abs(result[:, 2] - 2.0) < 0.3
    width = np.ptp(result[middle, 0])
    check(width > 1.3, f"the middle widened along the object's x axis (width {width:.2f})")
    settings.scale_axes = 'CONTROL'
    expect_error(bpy.ops.object.tetdeform_solve, "Pick the Empty")
    settings.scale_group = "Nowhere"
    expect_error(bpy.ops.object.tetdeform_solve, "does not exist")


volume_stiffness()
default_keeps_volume()
scale_region()
print("test_volume: all passed")
