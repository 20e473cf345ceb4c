"""A bar bound as a mesh and bent a quarter circle by an Empty: result key, untouched Basis,
no inverted tets, volume within 1%, the metrics, the heat map, save and reload, solve again."""
import math
import os
import sys
import tempfile

import bpy
import numpy as np
from mathutils import Matrix

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import support  # noqa: E402
from support import check, positions, scene  # noqa: E402


def bend_and_solve():
    print("bar: bind, bend 90 degrees, solve (LSD)")
    scene.clear_scene()
    bar, _empty = scene.bar_scene(degrees=90)
    check(support.helpers.is_bound(bar), "the bar is bound")
    rest = positions(bar)
    scene.solve(bar)
    support.check_solved(bar, rest, volume_tolerance=0.01)
    members, expected = support.expected_handle_positions(bar, 0, rest)
    result = positions(bar, "TetDeform")
    check(np.abs(result[members] - expected).max() < 1e-4, "the top follows the Empty")
    check(np.linalg.norm(result - rest, axis=1).max() > 2.0, "the bar really bent")
    anchors = support.helpers.vertex_group_members(bar, "Bottom")
    check(np.abs(result[anchors] - rest[anchors]).max() < 1e-6, "the bottom stayed")
    return bar, rest


def compare_metrics(bar, rest):
    print("bar: IMR and ARAP replace the key; another name makes another key")
    for metric in ("IMR", "ARAP"):
        scene.solve(bar, metric=metric)
        support.check_solved(bar, rest)
        check(len(bar.data.shape_keys.key_blocks) == 2, f"{metric} replaced the TetDeform key")
    scene.solve(bar, metric='LSD', result_shape_key="Bend LSD", use_heat_map=True)
    support.check_solved(bar, rest)
    keys = bar.data.shape_keys.key_blocks
    differ = np.abs(positions(bar, "TetDeform") - positions(bar, "Bend LSD")).max() > 1e-3
    check(len(keys) == 3 and differ, "the new key holds LSD, the old one still ARAP")
    heat = bar.data.color_attributes.get(support.helpers.HEAT_MAP_ATTRIBUTE)
    check(heat is not None and len(heat.data) == len(rest), "the distortion colors were written")
    bar.tetdeform.result_shape_key = "TetDeform"


def save_reload_solve(rest):
    print("bar: save, reload, solve again")
    path = os.path.join(tempfile.mkdtemp(prefix="tetdeform_"), "bar.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    bpy.ops.wm.open_mainfile(filepath=path)
    bar = bpy.data.objects["Bar"]
    check(support.helpers.is_bound(bar), "the bind survived the reload")
    empty = bar.tetdeform.handles[0].control
    check(empty is not None, "the handle's control survived the reload")
    empty.matrix_world = scene.bar_bend_matrix(bar, 60) @ Matrix.Rotation(math.radians(20), 4, 'Z')
    scene.solve(bar, metric='LSD')
    support.check_solved(bar, rest, volume_tolerance=0.01)
    members, expected = support.expected_handle_positions(bar, 0, rest)
    check(np.abs(positions(bar, "TetDeform")[members] - expected).max() < 1e-4,
          "the reloaded bar follows the moved Empty")


bar, rest = bend_and_solve()
compare_metrics(bar, rest)
save_reload_solve(rest)
print("test_bar: all passed")
