"""A character's rig data (issue 26, items 5 to 8), measured on the evaluated mesh: anchors painted
below 0.5 are refused by name (Solve slid the whole bar by 1.0); an object or mesh linked from a
library is refused by every operator, nothing changed (Solve wrote into the linked mesh in
memory, lost on reopening), and a library override's refusal is about the library, not a linked
duplicate; a shape key the add-on did not write is never overwritten by the result (a sculpt
changed by 0.65); renamed bones, handle groups and anchor groups are followed by Solve and Bake
(they were refused), and a bone picked again under its new name keeps its rest pose."""
import math
import os
import sys
import tempfile

import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import support  # noqa: E402
from support import addon, check, expect_error, positions, scene  # noqa: E402

live = sys.modules["tetdeform.live"]
CELLS, SIZE = (2, 2, 8), (1.0, 1.0, 4.0)
LIFT = 1.0  # how far the handle's Empty is moved up


def evaluated(obj):
    return scene.evaluated_positions(obj)


def bar(name="Bar", anchor_weight=1.0):
    """A bound 1 x 1 x 4 bar: Bottom anchors painted at anchor_weight, its Top ring a group."""
    bpy.ops.mesh.tetdeform_bar_add(cells=CELLS, size=SIZE)
    obj = bpy.context.active_object
    obj.name = obj.data.name = name
    rest = positions(obj)
    bottom = obj.vertex_groups.new(name="Bottom")
    bottom.add([int(i) for i in np.flatnonzero(rest[:, 2] < 1e-4)], anchor_weight, 'REPLACE')
    scene.vertex_group(obj, "Top", lambda co: co.z > SIZE[2] - 1e-4)
    scene.bind(obj, 'TETRAHEDRALIZE')
    obj.tetdeform.anchor_group = "Bottom"
    return obj


def lifted_bar(name="Bar", anchor_weight=1.0):
    """(bar, rest positions, its Top handle's Empty moved up by LIFT)."""
    obj = bar(name, anchor_weight)
    empty = scene.add_handle(obj, "Top")
    empty.location.z += LIFT
    bpy.context.view_layer.update()
    return obj, positions(obj).copy(), empty


def group(obj, name):
    return addon.helpers.vertex_group_members(obj, name)


def check_solve_inverted(obj):
    s = obj.tetdeform
    check(s.stat_inverted == 0 and s.stat_min_det > 0,
          f"0 inverted tets (min det J {s.stat_min_det:.3f})")


def check_unchanged(obj, before, what):
    moved = np.abs(evaluated(obj) - before).max()
    check(moved == 0.0, f"{what}: the shown mesh is unchanged ({moved:.2g})")


# --- item 5: anchors painted below 0.5 ----------------------------------------------------------

def soft_anchors_refused():
    print("rigdata 5: anchors painted at 0.3 are refused by name on every path")
    scene.clear_scene()
    obj, rest, _empty = lifted_bar("Soft", anchor_weight=0.3)
    fragment = "No vertex of the anchor group 'Bottom' of 'Soft' has a weight of 0.5 or more " \
               "(the highest is 0.3)"
    scene.activate(obj)
    expect_error(bpy.ops.object.tetdeform_solve, fragment)
    check_unchanged(obj, rest, "Solve")
    check(obj.data.shape_keys is None, "no shape key written")
    obj.tetdeform_bake.output = 'KEYS'
    bpy.context.scene.frame_start, bpy.context.scene.frame_end = 1, 2
    expect_error(bpy.ops.object.tetdeform_bake, fragment)
    check(obj.data.shape_keys is None, "Bake: no frame key written")
    try:
        live.LiveSession(obj)
    except addon.common.UserError as error:
        check(fragment in str(error), f"Live refuses it too: {error}")
    else:
        raise AssertionError("Live started with no anchor held")

    obj.shape_key_add(name="Basis")
    twisted = obj.shape_key_add(name="Up", from_mix=False)
    twisted.data.foreach_set("co", (rest + [0.0, 0.0, 0.2]).astype(np.float32).ravel())
    obj.tetdeform_morph.targets.add().shape_key = "Up"
    obj.tetdeform_morph.anchor_group = "Bottom"
    keys = [k.name for k in obj.data.shape_keys.key_blocks]
    expect_error(bpy.ops.object.tetdeform_morph, fragment)
    check([k.name for k in obj.data.shape_keys.key_blocks] == keys, "Morph: no key added")

    print("rigdata 5: the same anchors painted at 1 hold the bottom")
    bottom = obj.vertex_groups["Bottom"]
    bottom.add([int(i) for i in group(obj, "Bottom")], 1.0, 'REPLACE')
    obj.shape_key_remove(obj.data.shape_keys.key_blocks["Up"])
    scene.solve(obj)
    check_solve_inverted(obj)
    shown = evaluated(obj)
    held = np.abs(shown[group(obj, "Bottom")] - rest[group(obj, "Bottom")]).max()
    lifted = np.abs(shown[group(obj, "Top")][:, 2] - rest[group(obj, "Top")][:, 2] - LIFT).max()
    check(held < 1e-6 and lifted < 1e-5,
          f"the bottom stays ({held:.2g}), the top rises by {LIFT} ({lifted:.2g})")


# --- item 6: objects from a library --------------------------------------------------------------

def library_file(folder):
    """Saves a bound bar whose Top Empty is lifted (a Solve would move it) in folder."""
    bpy.ops.wm.read_homefile(use_empty=True)
    lifted_bar("Linked")
    path = os.path.join(folder, "library.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    return path


def link(path):
    """A new file with the library's bar and Empty linked into its scene."""
    bpy.ops.wm.read_homefile(use_empty=True)
    with bpy.data.libraries.load(path, link=True) as (_source, target):
        target.objects = ["Linked", "Linked Top"]
    for obj in target.objects:
        bpy.context.scene.collection.objects.link(obj)
    bpy.context.view_layer.update()
    return target.objects[0]


OPERATORS = ("tetdeform_bind", "tetdeform_unbind", "tetdeform_solve", "tetdeform_bake",
             "tetdeform_morph", "tetdeform_transfer", "tetdeform_live")


def check_refused_everywhere(obj, fragment, operators=OPERATORS):
    scene.activate(obj)
    before = evaluated(obj)
    bind = obj[addon.helpers.BIND_KEY]["fingerprint"]
    for name in operators:
        expect_error(getattr(bpy.ops.object, name), fragment)
    check_unchanged(obj, before, ", ".join(operators))
    check(obj.data.shape_keys is None, "no shape key was written into the mesh")
    check(addon.helpers.is_bound(obj) and obj[addon.helpers.BIND_KEY]["fingerprint"] == bind,
          "the bind is the library's")


def linked_objects_refused():
    print("rigdata 6: a bar linked from a library is refused by every operator")
    with tempfile.TemporaryDirectory() as folder:
        path = library_file(folder)
        obj = link(path)
        check(obj.library is not None, "the bar is linked")
        check_refused_everywhere(obj, "'Linked' is linked from the library")
        message = addon.common.library_problem(obj)
        check("Make Local" in message and "Library Override > Make" in message,
              "it says how to make it local or an override")

        print("rigdata 6: a library override of it, its mesh still linked")
        override = obj.override_create(remap_local_usages=True)
        check(override.data.library is not None and override.data.users > 1,
              f"the override's mesh is linked ({override.data.users} users)")
        check_refused_everywhere(override, "The mesh 'Linked' of the library override 'Linked' "
                                           "is linked from the library")
        problem = addon.common.library_problem(override, writes_object=False)
        check("linked duplicate" not in problem and "Make Single User" in problem,
              "not called a linked duplicate; it says to give it its own mesh")

        print("rigdata 6: the override with its own mesh: Solve works and is saved")
        scene.activate(override)
        bpy.ops.object.make_single_user(object=True, obdata=True)
        override = bpy.context.active_object
        check(override.override_library is not None and override.data.library is None,
              "an override with a local mesh")
        expect_error(bpy.ops.object.tetdeform_bind, "is a library override: Blender saves it "
                                                    "without TetDeform's bind")
        expect_error(bpy.ops.object.tetdeform_unbind, "is a library override")
        rest = positions(override).copy()
        bpy.ops.object.tetdeform_solve()
        check_solve_inverted(override)
        top = group(override, "Top")
        rise = (evaluated(override)[top] - rest[top])[:, 2].min()
        check(abs(rise - LIFT) < 1e-5, f"the shown top rose by {rise:.6f}")
        saved = os.path.join(folder, "shot.blend")
        bpy.ops.wm.save_as_mainfile(filepath=saved)
        bpy.ops.wm.open_mainfile(filepath=saved)
        reopened = next(o for o in bpy.data.objects if o.override_library is not None
                        and o.type == 'MESH')
        rise = (evaluated(reopened)[top] - rest[top])[:, 2].min()
        check(abs(rise - LIFT) < 1e-5, f"saved and reopened, the shown top is still up "
                                       f"({rise:.6f})")
    bpy.ops.wm.read_homefile(use_empty=True)


# --- item 7: a shape key of the Result Key's name ------------------------------------------------

def sculpted_key_kept():
    print("rigdata 7: a sculpted key named like the Result Key is never overwritten")
    scene.clear_scene()
    obj, rest, empty = lifted_bar("Sculpted")
    obj.shape_key_add(name="Basis")
    sculpt = obj.shape_key_add(name="TetDeform", from_mix=False)
    sculpted = rest + [0.65, 0.0, 0.0] * (rest[:, 2:3] > 2.0)
    sculpt.data.foreach_set("co", sculpted.astype(np.float32).ravel())
    sculpt.value = 1.0
    shown = evaluated(obj)
    scene.activate(obj)
    expect_error(bpy.ops.object.tetdeform_solve, "The shape key 'TetDeform' of 'Sculpted' was "
                                                 "not written by TetDeform")
    check_unchanged(obj, shown, "Solve")
    try:
        live.LiveSession(obj)
    except addon.common.UserError as error:
        check("Rename that key, or choose another Result Key name" in str(error),
              "Live refuses it too, saying what to do")
    else:
        raise AssertionError("Live started on the sculpted key")

    print("rigdata 7: renamed, the sculpt stays and Solve writes its own key, again and again")
    sculpt.name = "Sculpt"
    sculpt.value = 0.0
    for _ in range(2):
        scene.solve(obj)
        check_solve_inverted(obj)
    kept = np.abs(positions(obj, "Sculpt") - sculpted).max()
    check(kept < 1e-6, f"the sculpt is as it was ({kept:.2g})")

    print("rigdata 7: what Live wrote is the add-on's too")
    empty.location.z += 0.5
    bpy.context.view_layer.update()
    session = live.LiveSession(obj)
    for _ in range(3):
        session.update(0.05)
    session.finish()
    result = obj.data.shape_keys.key_blocks["TetDeform"]
    check(addon.results.is_written(obj, result), "Live's key is recorded as the add-on's")
    empty.location.z -= 0.5
    bpy.context.view_layer.update()
    scene.solve(obj)
    check_solve_inverted(obj)
    top = group(obj, "Top")
    rise = (evaluated(obj)[top] - rest[top])[:, 2].min()
    check(abs(rise - LIFT) < 1e-5, f"the shown top rose by {rise:.6f}")

    print("rigdata 7: the add-on's key edited by hand is kept too")
    edited = positions(obj, "TetDeform") + [0.0, 0.3, 0.0]
    result.data.foreach_set("co", edited.astype(np.float32).ravel())
    expect_error(bpy.ops.object.tetdeform_solve, "was not written by TetDeform")
    check(np.abs(positions(obj, "TetDeform") - edited).max() < 1e-6, "the edit is kept")

    print("rigdata 7: a key written by an add-on that kept no record is the add-on's")
    del obj.data.shape_keys[addon.results.WRITTEN_KEYS]
    scene.solve(obj)
    rise = (evaluated(obj)[top] - rest[top])[:, 2].min()
    check(abs(rise - LIFT) < 1e-5 and np.abs(evaluated(obj)[:, 1] - rest[:, 1]).max() < 0.29,
          f"overwritten as before (the shown top rose by {rise:.6f})")
    del obj.data.shape_keys[addon.results.WRITTEN_KEYS]
    obj.tetdeform.has_stats = False
    expect_error(bpy.ops.object.tetdeform_solve, "was not written by TetDeform")


# --- item 8: renames ----------------------------------------------------------------------------

def boned_bar():
    """(bar, rest, armature, the Tip bone's rest world matrix); the bar's Top handle follows
    Tip."""
    scene.clear_scene()
    obj = bar("Renamed")
    arm = support.armature("Rig")
    scene.activate(obj)
    obj.vertex_groups.active_index = obj.vertex_groups["Top"].index
    bpy.ops.object.tetdeform_handle_add(create_empty=False)
    handle = obj.tetdeform.handles[-1]
    handle.control = arm
    handle.bone = "Tip"
    rest_tip = np.array(arm.matrix_world @ arm.pose.bones["Tip"].matrix)
    return obj, positions(obj).copy(), arm, rest_tip


def pose(arm, bone, degrees):
    arm.pose.bones[bone].rotation_euler = (math.radians(degrees), 0.0, 0.0)
    bpy.context.view_layer.update()


def off_bone(obj, rest, arm, bone, rest_world):
    """How far the shown handle vertices are from where the bone puts them."""
    motion = np.array(arm.matrix_world @ arm.pose.bones[bone].matrix) @ np.linalg.inv(rest_world)
    members = group(obj, obj.tetdeform.handles[0].vertex_group)
    expected = rest[members] @ motion[:3, :3].T + motion[:3, 3]
    return np.abs(evaluated(obj)[members] - expected).max()


def solved_on_bone(obj, rest, arm, bone, rest_world, what):
    scene.solve(obj)
    check_solve_inverted(obj)
    error = off_bone(obj, rest, arm, bone, rest_world)
    check(error < 1e-5, f"{what}: the shown handle is on the bone ({error:.2g})")
    held = np.abs(evaluated(obj)[group(obj, obj.tetdeform.anchor_group)]
                  - rest[group(obj, obj.tetdeform.anchor_group)]).max()
    check(held < 1e-6, f"{what}: the anchors stay ({held:.2g})")


def renames_followed():
    print("rigdata 8: a renamed bone, handle group and anchor group are followed")
    obj, rest, arm, rest_tip = boned_bar()
    pose(arm, "Tip", 40.0)
    arm.data.bones["Tip"].name = "Forearm"
    check(addon.common.current_bone(obj.tetdeform.handles[0]) == "Forearm",
          "the handle list shows the bone's new name before any solve")
    solved_on_bone(obj, rest, arm, "Forearm", rest_tip, "bone renamed")
    check(obj.tetdeform.handles[0].bone == "Forearm", "the handle names the bone's new name")
    obj.vertex_groups["Top"].name = "Hand"
    obj.vertex_groups["Bottom"].name = "Pinned"
    solved_on_bone(obj, rest, arm, "Forearm", rest_tip, "groups renamed")
    check((obj.tetdeform.handles[0].vertex_group, obj.tetdeform.anchor_group)
          == ("Hand", "Pinned"), "the settings name the groups' new names")

    print("rigdata 8: the bone renamed and picked again by hand keeps its rest pose")
    arm.data.bones["Forearm"].name = "Lower"
    obj.tetdeform.handles[0].bone = "Lower"
    solved_on_bone(obj, rest, arm, "Lower", rest_tip, "picked again")

    print("rigdata 8: another bone picked records its pose as the rest, as before")
    obj.tetdeform.handles[0].bone = "Root"
    obj.tetdeform.handles[0].bone = "Lower"
    scene.solve(obj)
    still = np.abs(evaluated(obj) - rest).max()
    check(still < 1e-5, f"picked from another bone, the pose is the rest ({still:.2g})")

    print("rigdata 8: Bake follows renames made after a save and reopen")
    pose(arm, "Lower", 0.0)
    obj.tetdeform.handles[0].bone = "Lower"
    for frame, degrees in ((1, 0.0), (3, 50.0)):
        pose(arm, "Lower", degrees)
        arm.pose.bones["Lower"].keyframe_insert("rotation_euler", frame=frame)
    with tempfile.TemporaryDirectory() as folder:
        saved = os.path.join(folder, "renames.blend")
        bpy.ops.wm.save_as_mainfile(filepath=saved)
        bpy.ops.wm.open_mainfile(filepath=saved)
    obj, arm = bpy.data.objects["Renamed"], bpy.data.objects["Rig"]
    arm.data.bones["Lower"].name = "Hand.L"
    obj.vertex_groups["Hand"].name = "Palm"
    obj.vertex_groups["Pinned"].name = "Heel"
    bpy.context.scene.frame_start, bpy.context.scene.frame_end = 1, 3
    obj.tetdeform_bake.output = 'KEYS'
    obj.data.shape_keys.key_blocks["TetDeform"].value = 0.0  # Solve's result, off for the bake
    scene.activate(obj)
    bpy.ops.object.tetdeform_bake()
    check(obj.tetdeform_bake.stat_inverted == 0, "0 inverted tets in the bake")
    worst = 0.0
    for frame in (1, 2, 3):
        bpy.context.scene.frame_set(frame)
        worst = max(worst, off_bone(obj, rest, arm, "Hand.L", rest_tip))
    check(worst < 1e-5, f"every shown frame's handle is on the bone ({worst:.2g})")
    bpy.context.scene.frame_set(3)
    turned = np.abs(evaluated(obj) - rest).max()
    check(turned > 0.5, f"the last frame is turned ({turned:.3f})")

    print("rigdata 8: a deleted group is not mistaken for another one")
    obj.vertex_groups.remove(obj.vertex_groups["Palm"])
    scene.vertex_group(obj, "Other", lambda co: co.z > 3.0)
    expect_error(bpy.ops.object.tetdeform_solve, "group 'Palm' does not exist")


soft_anchors_refused()
linked_objects_refused()
sculpted_key_kept()
renames_followed()
print("character rigdata: all passed")
