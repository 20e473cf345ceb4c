"""Suzanne is open and non-manifold: binding her as a mesh must fail and suggest a cage; in a
voxel cage or a cage object she deforms, with object handles and with shape-key handles, and
the bind survives saving and reloading."""
import os
import sys
import tempfile

import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import support  # noqa: E402
from support import check, positions, scene  # noqa: E402


def refuse_mesh_bind():
    print("suzanne: binding as a mesh is refused with a cage suggestion")
    bpy.ops.mesh.primitive_monkey_add()
    suzanne = bpy.context.active_object
    suzanne.tetdeform.bind_mode = 'TETRAHEDRALIZE'
    support.expect_error(bpy.ops.object.tetdeform_bind, "cage")
    check(not support.helpers.is_bound(suzanne), "nothing was bound")
    bpy.data.objects.remove(suzanne)


def voxel_cage():
    print("suzanne: voxel cage, ear handle, solve")
    suzanne, _empty = scene.suzanne_scene()
    rest = positions(suzanne)
    kind, tets, count = support.helpers.bind_summary(suzanne)
    check(kind == 'VOXEL_CAGE' and tets > 0 and count == len(rest),
          f"bound in a voxel cage of {tets} tets")
    scene.solve(suzanne)
    support.check_solved(suzanne, rest, volume_tolerance=0.01)
    members, expected = support.expected_handle_positions(suzanne, 0, rest)
    check(np.abs(positions(suzanne, "TetDeform")[members] - expected).max() < 1e-4,
          "the ear follows the Empty (through the cage)")
    return suzanne, rest


def shape_key_handles(suzanne, rest):
    print("suzanne: handles from a shape key")
    suzanne.shape_key_add(name="Pose", from_mix=False)
    pose = suzanne.data.shape_keys.key_blocks["Pose"]
    right_ear = np.flatnonzero(rest[:, 0] < -0.9)
    moved = rest.copy()
    moved[right_ear, 2] += 0.25
    pose.data.foreach_set("co", moved.astype(np.float32).ravel())
    pose.value = 1.0
    scene.solve(suzanne, handle_shape_key="Pose")
    support.check_solved(suzanne, rest)
    result = positions(suzanne, "TetDeform")
    check(np.abs(result[right_ear] - moved[right_ear]).max() < 1e-4,
          "the right ear stays where the key put it")
    members, expected = support.expected_handle_positions(suzanne, 0, rest)
    check(np.abs(result[members] - expected).max() < 1e-4, "the left ear still follows its Empty")
    check(pose.value == 0.0, "the pose key is muted so its motion is not shown twice")
    suzanne.tetdeform.handle_shape_key = ""


def cage_object(suzanne, rest):
    print("suzanne: a cage object of her own")
    bpy.ops.mesh.primitive_cube_add(size=1.0)
    cage = bpy.context.active_object
    cage.name = "Cage"
    cage.scale = (3.0, 2.0, 2.2)
    cage.display_type = 'WIRE'
    scene.bind(suzanne, 'CAGE_OBJECT', cage_object=cage, quality=1.5, max_volume=0.0005)
    kind, tets, _ = support.helpers.bind_summary(suzanne)
    check(kind == 'CAGE_OBJECT', f"bound in the cage object ({tets} tets)")
    suzanne.tetdeform.handles[0].control.location.z += 0.3  # binding made its pose the rest
    scene.solve(suzanne)
    support.check_solved(suzanne, rest)
    members, expected = support.expected_handle_positions(suzanne, 0, rest)
    check(np.abs(positions(suzanne, "TetDeform")[members] - expected).max() < 1e-4,
          "the ear follows the Empty through the cage object")


def save_reload_solve(rest):
    print("suzanne: save, reload, solve again")
    path = os.path.join(tempfile.mkdtemp(prefix="tetdeform_"), "suzanne.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    bpy.ops.wm.open_mainfile(filepath=path)
    suzanne = bpy.data.objects["Suzanne"]
    check(support.helpers.bind_summary(suzanne)[0] == 'CAGE_OBJECT',
          "the cage bind survived the reload")
    suzanne.tetdeform.handles[0].control.location.z += 0.2
    scene.solve(suzanne)
    support.check_solved(suzanne, rest)


scene.clear_scene()
refuse_mesh_bind()
suzanne, rest = voxel_cage()
shape_key_handles(suzanne, rest)
cage_object(suzanne, rest)
save_reload_solve(rest)
print("test_suzanne: all passed")
