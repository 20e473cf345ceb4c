"""Rigs (issue 19, items 1 and 4): a handle follows its control's motion relative to the deformed
object, as a Hook does, in Solve, Bake Handles and Live. A control parented to the object, or a
rig whose root carries object and controls together, deforms nothing; a bone of an armature is a
control (its pose drives the handle; an armature action bakes); an Empty parented to a bone still
works; a missing bone is refused by name."""
import math
import os
import sys

import bpy
import numpy as np
from mathutils import Matrix, Vector

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import support  # noqa: E402
from support import addon, check, expect_error, positions, scene  # noqa: E402

live = sys.modules["tetdeform.live"]
CELLS, SIZE = (2, 2, 8), (1.0, 1.0, 4.0)
# The figures of a result that deforms nothing: the key is the rest shape to float32 precision.
REST_TOLERANCE = 1e-5


def small_bar(name):
    """A 1 x 1 x 4 bar standing on the origin, anchored at the bottom, its top ring a group."""
    bpy.ops.mesh.tetdeform_bar_add(cells=CELLS, size=SIZE)
    bar = bpy.context.active_object
    bar.name = name
    scene.vertex_group(bar, "Bottom", lambda co: co.z < 1e-4)
    scene.vertex_group(bar, "Top", lambda co: co.z > SIZE[2] - 1e-4)
    scene.bind(bar, 'TETRAHEDRALIZE')
    bar.tetdeform.anchor_group = "Bottom"
    return bar


def top(bar):
    return addon.helpers.vertex_group_members(bar, "Top")


def solved_key(bar):
    scene.solve(bar)
    s = bar.tetdeform
    check(s.stat_inverted == 0, f"0 inverted tets ({s.stat_status}, handle error "
                                f"{s.stat_handle_error:.2g})")
    return positions(bar, s.result_shape_key).copy()


def parent_keep_transform(child, parent, bone=""):
    """Ctrl+P (Keep Transform): parented to the object, or to one of its bones; parent None:
    Alt+P (Clear and Keep Transformation)."""
    bpy.context.view_layer.update()
    world = child.matrix_world.copy()
    child.parent = parent
    child.parent_type, child.parent_bone = ('BONE', bone) if bone else ('OBJECT', "")
    bpy.context.view_layer.update()
    child.matrix_world = world
    bpy.context.view_layer.update()


def move_object(obj, offset=(3.0, 0.0, 0.0), degrees=90.0):
    obj.matrix_world = (Matrix.Translation(offset) @ Matrix.Rotation(math.radians(degrees), 4, 'Z')
                        @ obj.matrix_world)
    bpy.context.view_layer.update()


def bar_with_parented_empty(name):
    """(bar, its rest positions, the Empty of its Top handle parented to it)."""
    scene.clear_scene()
    bar = small_bar(name)
    empty = scene.add_handle(bar, "Top")
    parent_keep_transform(empty, bar)
    return bar, positions(bar).copy(), empty


def bake_keys(bar, frames):
    """Bakes frames (first, last) as shape keys; returns the frame keys' names."""
    bpy.context.scene.frame_start, bpy.context.scene.frame_end = frames
    scene.activate(bar)
    bar.tetdeform_bake.output = 'KEYS'
    bpy.ops.object.tetdeform_bake()
    keys = addon.animation_io.owned_keys(bar, bar.tetdeform_bake.key_prefix)
    check(len(keys) == frames[1] - frames[0] + 1, f"{len(keys)} frame keys")
    check(bar.tetdeform_bake.stat_inverted == 0, "0 inverted tets")
    return keys


def parented_control_follows_the_object():
    print("rigs 1: an Empty parented to the bar deforms nothing when the bar moves")
    bar, rest, empty = bar_with_parented_empty("Parented")
    move_object(bar)
    key = solved_key(bar)
    moved = np.abs(key - rest).max()
    check(moved < REST_TOLERANCE, f"Solve: the key is the rest shape (largest move {moved:.2g}; "
                                  "4.0 before the fix)")
    check(abs(bar.tetdeform.stat_volume_ratio - 1) < 1e-6,
          f"volume ratio {bar.tetdeform.stat_volume_ratio:.7f}")

    session = live.LiveSession(bar)
    for _ in range(20):
        session.update(0.05)
    moved = np.abs(positions(bar, "TetDeform") - rest).max()
    check(moved < REST_TOLERANCE, f"Live: the key stays the rest shape ({moved:.2g})")

    print("rigs 1: moved relative to the bar, in the bar's space")
    offset = Vector((0.5, 0.0, 0.0))
    empty.matrix_world = (bar.matrix_world @ Matrix.Translation(offset)
                          @ bar.matrix_world.inverted() @ empty.matrix_world)
    bpy.context.view_layer.update()
    key = solved_key(bar)
    error = np.abs(key[top(bar)] - rest[top(bar)] - np.array(offset)).max()
    check(error < 1e-5, f"the top moves (0.5, 0, 0) in the bar's own axes ({error:.2g})")


def parented_control_bakes_undeformed():
    print("rigs 1: Bake Handles of a bar carried by its animation with a parented Empty")
    bar, rest, _empty = bar_with_parented_empty("Carried")
    frames = (1, 5)
    for frame, (x, degrees) in zip(frames, ((0.0, 0.0), (4.0, 120.0))):
        bar.location = (x, 0.0, 0.0)
        bar.rotation_euler = (0.0, 0.0, math.radians(degrees))
        bar.keyframe_insert("location", frame=frame)
        bar.keyframe_insert("rotation_euler", frame=frame)
    keys = bake_keys(bar, frames)
    worst = max(np.abs(positions(bar, name) - rest).max() for name in keys)
    # 1.2 before: each frame started from the one before in that frame's turned solve frame.
    check(worst < REST_TOLERANCE, f"every baked frame is the rest shape ({worst:.2g})")


def bone_motion(rig, bone, rest_world):
    """The bone's world motion since rest_world, from its pose matrix (numpy 4x4)."""
    return np.array(rig.matrix_world @ rig.pose.bones[bone].matrix) @ np.linalg.inv(rest_world)


def moved_by(motion, points):
    return points @ motion[:3, :3].T + motion[:3, 3]


def bone_handle(bar, rig, bone):
    scene.activate(bar)
    bar.vertex_groups.active_index = bar.vertex_groups["Top"].index
    bpy.ops.object.tetdeform_handle_add(create_empty=False)
    handle = bar.tetdeform.handles[-1]
    handle.control = rig
    handle.bone = bone
    return handle


def boned_bar(name):
    """(bar, its rest positions, an armature, its Tip bone's rest world matrix, the bar's Top
    handle driven by Tip)."""
    scene.clear_scene()
    bar = small_bar(name)
    rig = support.armature("Rig")
    rest_tip = np.array(rig.matrix_world @ rig.pose.bones["Tip"].matrix)
    return bar, positions(bar).copy(), rig, rest_tip, bone_handle(bar, rig, "Tip")


def bone_drives_handle():
    print("rigs 4: a bone is a control; the rig's root carries mesh and bone together")
    bar, rest, rig, rest_tip, handle = boned_bar("Boned")
    tip = rig.pose.bones["Tip"]
    tip.rotation_euler = (math.radians(30), 0.0, 0.0)
    tip.location = (0.0, 0.3, 0.0)
    bpy.context.view_layer.update()
    key = solved_key(bar)
    expected = moved_by(bone_motion(rig, "Tip", rest_tip), rest[top(bar)])
    error = np.abs(key[top(bar)] - expected).max()
    check(error < 1e-5, f"the top follows the bone's pose ({error:.2g})")
    posed = key

    parent_keep_transform(bar, rig)
    move_object(rig)
    key = solved_key(bar)
    same = np.abs(key - posed).max()
    check(same < REST_TOLERANCE, f"the armature moved with the bar parented to it: the same "
                                 f"shape ({same:.2g})")

    parent_keep_transform(bar, None)
    parent_keep_transform(bar, rig, bone="Root")
    rig.pose.bones["Root"].rotation_euler = (0.0, math.radians(45), 0.0)
    bpy.context.view_layer.update()
    key = solved_key(bar)
    same = np.abs(key - posed).max()
    check(same < REST_TOLERANCE, f"the root bone posed with the bar parented to it: the same "
                                 f"shape ({same:.2g})")

    print("rigs 4: a missing bone is refused by name, the key untouched")
    handle.bone = "Nope"
    expect_error(bpy.ops.object.tetdeform_solve, "has no bone 'Nope'")
    check(np.array_equal(positions(bar, "TetDeform"), key), "the result key is unchanged")


def armature_action_bakes():
    print("rigs 4: an armature action baked over frames")
    bar, rest, rig, rest_tip, _handle = boned_bar("Action")
    tip = rig.pose.bones["Tip"]
    frames = (1, 6)
    for frame, degrees in zip(frames, (0.0, 40.0)):
        tip.rotation_euler = (math.radians(degrees), 0.0, 0.0)
        tip.keyframe_insert("rotation_euler", frame=frame)
    keys = bake_keys(bar, frames)
    worst = 0.0
    for frame, name in zip(range(frames[0], frames[1] + 1), keys):
        bpy.context.scene.frame_set(frame)
        expected = moved_by(bone_motion(rig, "Tip", rest_tip), rest[top(bar)])
        worst = max(worst, np.abs(positions(bar, name)[top(bar)] - expected).max())
    check(worst < 1e-5, f"every frame's top follows the bone at that frame ({worst:.2g})")
    bpy.context.scene.frame_set(frames[1])
    turned = np.abs(positions(bar, keys[-1]) - rest).max()
    check(turned > 0.3, f"the last frame is turned ({turned:.3f})")


def empty_on_bone_still_works():
    print("rigs 4: an Empty parented to a bone drives the handle as before")
    scene.clear_scene()
    bar = small_bar("EmptyOnBone")
    rest = positions(bar).copy()
    rig = support.armature("Rig")
    empty = scene.add_handle(bar, "Top")
    parent_keep_transform(empty, rig, bone="Tip")
    rest_empty = np.array(empty.matrix_world)
    rig.pose.bones["Tip"].rotation_euler = (0.0, math.radians(-35), 0.0)
    bpy.context.view_layer.update()
    key = solved_key(bar)
    motion = np.array(empty.matrix_world) @ np.linalg.inv(rest_empty)
    error = np.abs(key[top(bar)] - moved_by(motion, rest[top(bar)])).max()
    check(error < 1e-5, f"the top follows the Empty on the bone ({error:.2g})")
    check(bar.tetdeform.stat_handle_error < 1e-5,
          f"handle error {bar.tetdeform.stat_handle_error:.2g}")


parented_control_follows_the_object()
parented_control_bakes_undeformed()
bone_drives_handle()
armature_action_bakes()
empty_on_bone_still_works()
print("rigs: all passed")
