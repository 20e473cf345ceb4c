"""Bind (Mesh mode) under a small or large unapplied scale (issue 19, item 3): the surface check
was not exact, so the near-coplanar neighbours of a bar whose rotation was applied (float32
coordinates off the axis planes) counted as self-intersecting at some scales: 108 pairs at
0.001, 3 at 1000, none once the scale was applied. Failed before the fix. A mesh that does
intersect itself is still refused at every scale, with the place named."""
import math
import os
import sys

import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import support  # noqa: E402
from support import check, expect_error, scene  # noqa: E402

helpers = support.helpers
bind, solve = bpy.ops.object.tetdeform_bind, bpy.ops.object.tetdeform_solve


def turned_bar(name, rotation, offset=(0.0, 0.0, 0.0)):
    """The add-on's 4 x 4 x 16 bar with a rotation (and an offset) applied to its mesh data."""
    bpy.ops.mesh.tetdeform_bar_add(cells=(4, 4, 16))
    bar = bpy.context.active_object
    bar.name = name
    bar.location, bar.rotation_euler = offset, rotation
    bpy.ops.object.transform_apply(location=True, rotation=True, scale=False)
    return bar


def check_flip_free_bind(obj):
    kind, mesh, _embedding, count = helpers.load_bind(obj)
    check(kind == 'TETRAHEDRALIZE' and count == len(obj.data.vertices),
          f"'{obj.name}' is bound as a mesh ({mesh.num_tets} tets)")
    world = helpers.SolveFrame(obj).tet_mesh(mesh)
    check(world.flipped_count == 0 and world.tet_volumes.min() > 0,
          f"no tet inverted or flat in world lengths (smallest volume {world.tet_volumes.min():.3g})")


def clean_bars_bind():
    print("bind scale 1: a clean bar with its rotation applied binds at scale 0.001 and 1000")
    for rotation, scale in (((0.5, 0.0, 0.0), 0.001), ((0.3, 0.7, 0.1), 1000.0),
                            ((0.0, math.pi / 2, 0.0), 0.0001)):
        scene.clear_scene()
        bar = turned_bar(f"Bar x {scale:g}", rotation)
        bar.scale = (scale, scale, scale)
        bpy.context.view_layer.update()
        scene.bind(bar, 'TETRAHEDRALIZE', quality=2.0, max_volume=0.0005)
        check_flip_free_bind(bar)


def scaled_bar_solves():
    print("bind scale 2: the bar bound at scale 0.001 solves flip-free")
    scene.clear_scene()
    bar = turned_bar("Small bar", (0.5, 0.0, 0.0))
    bar.scale = (0.001, 0.001, 0.001)
    bpy.context.view_layer.update()
    rest = support.positions(bar)
    # The bar's ends: its long axis (z before the turn) now points along (0, -sin, cos) 0.5.
    axis = np.array([0.0, -math.sin(0.5), math.cos(0.5)])
    scene.vertex_group(bar, "Bottom", lambda co: np.dot(co, axis) < 1e-4)
    scene.vertex_group(bar, "Top", lambda co: np.dot(co, axis) > 4.0 - 1e-4)
    scene.bind(bar, 'TETRAHEDRALIZE', quality=2.0, max_volume=0.0005)
    bar.tetdeform.anchor_group = "Bottom"
    empty = scene.add_handle(bar, "Top")
    empty.location.x += 0.0005  # half a world millimetre sideways: a bend
    bpy.context.view_layer.update()
    scene.solve(bar)
    support.check_solved(bar, rest)


def intersecting_refused():
    print("bind scale 3: two bars crossing in one mesh are refused at every scale, the faces named")
    for scale in (0.0001, 0.001, 1.0, 1000.0):
        scene.clear_scene()
        first = turned_bar("Crossing", (0.5, 0.0, 0.0))
        second = turned_bar("Other", (0.0, 0.5, 0.3), offset=(0.3, 0.2, 1.0))
        scene.activate(first)
        second.select_set(True)
        bpy.ops.object.join()
        first.scale = (scale, scale, scale)
        bpy.context.view_layer.update()
        first.tetdeform.bind_mode = 'TETRAHEDRALIZE'
        expect_error(bind, "pairs of self-intersecting faces (first: the triangles through vertices")
        check(not helpers.is_bound(first), f"nothing was bound at scale {scale:g}")


clean_bars_bind()
scaled_bar_solves()
intersecting_refused()
print("test_bind_scale: all passed")
