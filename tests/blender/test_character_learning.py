"""Learn from Examples keeps the volume Volume Stiffness asks for (issue 26, item 2): the 6-long
bar with two volume-keeping examples (a bend and a twist, as a rig's corrective poses are), its
top pulled and pushed by 10% of the length, and bent half way to the bend example: the shown
(evaluated) mesh keeps its volume within 2% as a plain Solve does, the weights stay an affine
blend (no uniform scale of the body), and every tet stays positive."""
import os
import sys

import bpy
import numpy as np
from mathutils import Matrix

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from support import check, check_solved, helpers, positions, scene  # noqa: E402

LENGTH = scene.BAR_SIZE[2]


def shown_volume(obj):
    """The volume enclosed by obj's evaluated mesh (what the viewport shows; keys change no
    faces, so the mesh's own triangles serve)."""
    p = scene.evaluated_positions(obj)[helpers.triangles(obj.data)]
    return float(np.einsum("ij,ij->i", p[:, 0], np.cross(p[:, 1], p[:, 2])).sum() / 6.0)


def key_volume(obj, name, rest_volume):
    """The volume of a shape key's shape relative to the rest, shown alone."""
    keys = obj.data.shape_keys.key_blocks
    values = {k.name: k.value for k in keys}
    for k in keys:
        k.value = 1.0 if k.name == name else 0.0
    ratio = shown_volume(obj) / rest_volume
    for k in keys:
        k.value = values[k.name]
    return ratio


def weights(obj):
    """The solved weights shown in Last Solve, by name."""
    pairs = (item.rsplit(" ", 1) for item in obj.tetdeform_learning.stat_weights.split(", "))
    return {name: float(value) for name, value in pairs}


print("character learning: a bar with a bend and a twist example, Volume Stiffness 10")
scene.clear_scene()
bar, empty = scene.bar_scene(degrees=0)
rest = positions(bar)
rest_volume = shown_volume(bar)
check(abs(rest_volume - 6.0) < 1e-4, f"the rest bar's volume is {rest_volume:.5f}")
bend = scene.simple_deform_key(bar, 'BEND', 90.0, axis='Y')
twist = scene.simple_deform_key(bar, 'TWIST', 45.0)
for name in (bend, twist):
    ratio = key_volume(bar, name, rest_volume)
    check(abs(ratio - 1.0) < 0.01, f"the example '{name}' keeps its volume ({ratio:.4f})")
    scene.activate(bar)
    bpy.ops.object.tetdeform_example_toggle(key=name)
check(bar.tetdeform.volume_stiffness == 10.0, "Volume Stiffness is the panel's default, 10")

rest_matrix = empty.matrix_world.copy()
poses = {"pull 10%": Matrix.Translation((0.0, 0.0, 0.1 * LENGTH)) @ rest_matrix,
         "push 10%": Matrix.Translation((0.0, 0.0, -0.1 * LENGTH)) @ rest_matrix,
         "half-way bend": scene.bar_bend_matrix(bar, 45.0)}
for label, matrix in poses.items():
    empty.matrix_world = matrix
    ratios = {}
    for use in (False, True):
        bar.tetdeform_learning.use = use
        scene.solve(bar)
        check_solved(bar, rest)
        ratios[use] = shown_volume(bar) / rest_volume
    w = weights(bar)
    print(f"  {label}: shown volume learned {ratios[True]:.4f}, plain {ratios[False]:.4f}, "
          f"weights {bar.tetdeform_learning.stat_weights}")
    check(abs(ratios[False] - 1.0) < 0.02, f"{label}: the plain solve keeps the volume")
    check(abs(ratios[True] - 1.0) < 0.02,
          f"{label}: learning keeps the volume within 2% ({ratios[True]:.4f})")
    check(abs(sum(w.values()) - 1.0) < 2e-3,  # each shown to 3 decimals
          f"{label}: the weights sum to 1, an affine blend ({sum(w.values()):.3f})")
print("character learning: all checks passed")
