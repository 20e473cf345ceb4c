"""Learn from Examples: the bar learns from a shape key bent at an elbow (and from a second,
twisted key): with the handle's Empty where the elbow example has the top face, Solve writes
the example's shape, the weights are shown in Last Solve, the example keys stay untouched, every
tet stays positive; and the errors (no example ticked, a key that is Basis, a deleted key,
Basis itself as an example)."""
import math
import os
import sys

import bpy
import numpy as np
from mathutils import Matrix, Vector

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from support import addon, check, check_solved, expect_error, positions, scene  # noqa: E402

LENGTH = scene.BAR_SIZE[2]


def elbow_angle(z, turn):
    s = np.clip((z / LENGTH - 0.25) / 0.5, 0.0, 1.0)
    return turn * s * s * (3 - 2 * s)


def elbow(rest, turn):
    """rest bent in the x-z plane by `turn` radians in its middle half: the centre line's
    tangent turns smoothly there, the cross-sections stay rigid and turn with it (the Empty of
    scene.bar_bend_matrix bends the same way)."""
    out = rest.copy()
    for v, (x, _y, z) in enumerate(rest):
        s = (np.arange(400) + 0.5) * z / 400
        cx, cz = np.sin(elbow_angle(s, turn)).sum() * z / 400, np.cos(elbow_angle(s, turn)).sum() * z / 400
        a = elbow_angle(z, turn)
        out[v, 0], out[v, 2] = cx + x * math.cos(a), cz - x * math.sin(a)
    return out


def top_matrix(bar, turn):
    """The Empty's world matrix that puts the top face where elbow(turn) has it."""
    end = elbow(np.array([[0.0, 0.0, LENGTH]]), turn)[0]
    return bar.matrix_world @ Matrix.Translation(Vector(end)) @ Matrix.Rotation(turn, 4, 'Y')


def add_key(obj, name, points):
    if obj.data.shape_keys is None:
        obj.shape_key_add(name="Basis", from_mix=False)
    key = obj.shape_key_add(name=name, from_mix=False)
    key.data.foreach_set("co", points.ravel())
    key.value = 0.0
    return key


def tick(obj, name):
    scene.activate(obj)
    bpy.ops.object.tetdeform_example_toggle(key=name)


print("learning: the bar and an elbow example")
scene.clear_scene()
bar, empty = scene.bar_scene(degrees=0)
rest = positions(bar)
example = elbow(rest, math.pi / 2)
add_key(bar, "Elbow", example)
empty.matrix_world = top_matrix(bar, math.pi / 2)

scene.solve(bar)
plain_error = np.abs(positions(bar, "TetDeform") - example).max()
check(plain_error > 0.02 * LENGTH, f"plain deformation is {plain_error:.3f} off the example")

learning = bar.tetdeform_learning
learning.use = True
expect_error(bpy.ops.object.tetdeform_solve, "no example key is ticked")
expect_error(bpy.ops.object.tetdeform_example_toggle, "cannot", key="Basis")
tick(bar, "Elbow")
check([e.name for e in learning.examples] == ["Elbow"], "the key is ticked")
scene.solve(bar)
check_solved(bar, rest)
error = np.abs(positions(bar, "TetDeform") - example).max()
check(error < 0.01 * LENGTH, f"learning reproduces the example ({error:.2e} of {LENGTH} long)")
check(np.array_equal(positions(bar, "Elbow"), example.astype(np.float32)),
      "the example key is untouched")
check(learning.stat_weights.startswith("Rest ") and "Elbow 1.000" in learning.stat_weights,
      f"Last Solve shows the weights ({learning.stat_weights})")

print("learning: half-way, and from two examples")
empty.matrix_world = top_matrix(bar, math.pi / 4)
scene.solve(bar)
check_solved(bar, rest)
share = float(learning.stat_weights.split("Elbow ")[1])
check(0.2 < share < 0.8, f"half-way the elbow gets a weight in between ({share:.3f})")
twist = scene.simple_deform_key(bar, 'TWIST', 45.0)
tick(bar, twist)
empty.matrix_world = top_matrix(bar, math.pi / 2)
scene.solve(bar)
check_solved(bar, rest)
check(learning.stat_weights.count(",") == 2, f"three weights ({learning.stat_weights})")
error = np.abs(positions(bar, "TetDeform") - example).max()
check(error < 0.01 * LENGTH, f"with a second example the elbow is still reproduced ({error:.2e})")
learning.include_rest = False
scene.solve(bar)
check_solved(bar, rest)
check(not learning.stat_weights.startswith("Rest"), f"without the rest pose: {learning.stat_weights}")
learning.include_rest = True

print("learning: a cage bind")
scene.bind(bar, 'VOXEL_CAGE', cage_resolution=12)
scene.solve(bar)
s = bar.tetdeform
check(s.stat_status == "converged" and s.stat_inverted == 0,
      f"the voxel cage solve converged with 0 inverted tets ({s.stat_status})")
error = np.abs(positions(bar, "TetDeform") - example).max()
check(error < 0.03 * LENGTH, f"through the cage the elbow is followed ({error:.3f} of {LENGTH}, the "
                             "cage fit of the example key limits it)")
check("Elbow" in learning.stat_weights, f"weights shown ({learning.stat_weights})")
scene.bind(bar, 'TETRAHEDRALIZE', quality=2.0, max_volume=0.0005)

print("learning: from another object of the same topology")
source = bpy.data.objects.new("Thick Bar", bar.data.copy())
bpy.context.scene.collection.objects.link(source)
source.shape_key_clear()
thick = rest * np.array([1.5, 1.5, 1.0])
source.data.vertices.foreach_set("co", thick.ravel())
add_key(source, "Elbow", elbow(thick, math.pi / 2))
learning.source = source
learning.examples.clear()
tick(bar, "Elbow")
scene.solve(bar)
check_solved(bar, rest)
share = float(learning.stat_weights.split("Elbow ")[1])
check(0.5 < share < 1.5, f"the thick bar's elbow is learned ({learning.stat_weights})")
error = np.abs(positions(bar, "TetDeform") - example).max()
check(error < plain_error, f"and the thin bar bends more like it ({error:.3f}) than plainly "
                           f"({plain_error:.3f})")
other = bpy.data.objects.new("Other", bpy.data.meshes.new("Other"))
bpy.context.scene.collection.objects.link(other)
learning.source = other
expect_error(bpy.ops.object.tetdeform_solve, "topology")
learning.source = None
learning.examples.clear()
tick(bar, "Elbow")
tick(bar, twist)

print("learning: errors")
before = positions(bar, "TetDeform")
same = add_key(bar, "Same", rest)
tick(bar, "Same")
expect_error(bpy.ops.object.tetdeform_solve, "same as Basis")
tick(bar, "Same")
bar.shape_key_remove(same)
expect_error(bpy.ops.object.tetdeform_example_toggle, "not a shape key", key="Same")
check([e.name for e in learning.examples] == ["Elbow", twist], "the ticked keys are unchanged")
learning.examples.add().name = "Gone"
expect_error(bpy.ops.object.tetdeform_solve, "no longer exists")
check(np.array_equal(positions(bar, "TetDeform"), before), "a refused solve leaves the result key")
learning.use = False
scene.solve(bar)
check(learning.stat_weights == "", "a plain solve shows no weights")
print("learning: all checks passed")
