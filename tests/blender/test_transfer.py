"""Transfer (Eq. 7): a bar's bend and twist keys given to a thicker and a thinner copy (same
topology: the thicker tip turns less, the thinner more, as in the paper's Fig. 7), every key at
once, Suzanne's key (voxel cage) to a subdivided Suzanne by overlap, and the errors. Target keys
are relative to Basis; the target's mesh and Basis and the source are never changed."""
import os
import sys
import tempfile

import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from support import (addon, check, expect_error, positions, proportioned_copy,  # noqa: E402
                     scene, tip_turn)

transfer = bpy.ops.object.tetdeform_transfer
TMP = tempfile.mkdtemp(prefix="tetdeform_transfer_")


def bar_with_keys():
    """The demo bar with a Simple Deform bend key and a twist key (made by Blender)."""
    bpy.ops.mesh.tetdeform_bar_add(cells=(4, 4, 16), size=(1.0, 1.0, 4.0))
    bar = bpy.context.active_object
    bar.name = "Source"
    scene.bind(bar, 'TETRAHEDRALIZE', quality=2.0, max_volume=0.0005)
    scene.simple_deform_key(bar, 'BEND', 90, axis='Y')
    scene.simple_deform_key(bar, 'TWIST', 120)
    scene.vertex_group(bar, "Bottom", lambda co: co.z < 1e-4)
    return bar


def compatible():
    print("transfer: a bend key to a thicker and a thinner copy (same topology)")
    scene.clear_scene()
    source = bar_with_keys()
    source_before = {k.name: positions(source, k.name) for k in source.data.shape_keys.key_blocks}
    rest = positions(source)
    top = np.flatnonzero(rest[:, 2] > 4 - 1e-4)
    source_turn = tip_turn(rest, positions(source, "Bend"), top)
    turns = {}
    for thickness in (0.67, 1.5):
        target = proportioned_copy(source, f"Target {thickness}", thickness)
        target_rest = positions(target)
        target.tetdeform_transfer.source = source
        target.tetdeform_transfer.shape_key = "Bend"
        transfer()
        keys = target.data.shape_keys.key_blocks
        check("Bend" in keys and keys["Bend"].relative_key == keys["Basis"],
              f"'{target.name}' has the key 'Bend', relative to Basis")
        check(np.array_equal(positions(target), target_rest) and
              np.array_equal(positions(target, "Basis"), target_rest),
              "its mesh and Basis are unchanged")
        turns[thickness] = tip_turn(target_rest, positions(target, "Bend"), top)
        stats = target.tetdeform_transfer
        check(stats.stat_keys == 1 and stats.stat_unmatched == 0 and stats.stat_inverted == 0,
              "one key, every tet matched, 0 inverted")
    print(f"  tip turns: thinner {turns[0.67]:.1f}, source {source_turn:.1f}, "
          f"thicker {turns[1.5]:.1f} degrees")
    check(turns[1.5] < source_turn < turns[0.67],
          "the thicker bar's tip turns less than the source's, the thinner one's more")
    for name, before in source_before.items():
        check(np.array_equal(positions(source, name), before), f"the source's '{name}' is unchanged")
    return source


def all_keys(source):
    print("transfer: every key at once, and again (replaced, not piled up)")
    twist = source.data.shape_keys.key_blocks["Twist"]
    for frame, value in ((1, 0.0), (10, 1.0)):  # an animated key, as a bake's are
        twist.value = value
        twist.keyframe_insert("value", frame=frame)
    target = proportioned_copy(source, "All Keys", 1.2)
    target.tetdeform_transfer.source = source
    target.tetdeform_transfer.shape_key = ""
    transfer()
    names = [k.name for k in target.data.shape_keys.key_blocks]
    check(names == ["Basis", "Bend", "Twist"], f"keys {names}")
    curve = scene.fcurves(target.data.shape_keys).find('key_blocks["Twist"].value')
    check(curve is not None and [tuple(p.co) for p in curve.keyframe_points] ==
          [(1.0, 0.0), (10.0, 1.0)], "the Twist key is keyed as in the source")
    bpy.context.scene.frame_set(10)
    shown = addon.animation_io.evaluated_positions(bpy.context, target)
    check(np.abs(shown - positions(target, "Twist")).max() < 1e-5,
          "at frame 10 the target shows its transferred twist")
    bpy.context.scene.frame_set(1)
    first = positions(target, "Twist").copy()
    transfer()
    names = [k.name for k in target.data.shape_keys.key_blocks]
    check(names == ["Basis", "Bend", "Twist"] and
          np.abs(positions(target, "Twist") - first).max() < 1e-6,
          "transferring again replaces the keys with the same result")
    return target


def point_cache(source):
    print("transfer: a source's point cache (a baked sequence) frame by frame")
    rest = positions(source)
    frames = [rest, positions(source, "Bend"), positions(source, "Twist")]
    path = os.path.join(TMP, "source.pc2")
    addon.animation_io.write_pc2(path, frames, 1)
    addon.animation_io.attach_mesh_cache(bpy.context, source, "Baked", path, 1)
    target = proportioned_copy(source, "Cache Target", 1.2)
    target.tetdeform_transfer.source = source
    transfer()
    modifier = target.modifiers.get("Baked")
    check(modifier is not None and modifier.type == 'MESH_CACHE', "the target plays a Mesh Cache")
    _start, _rate, written = addon.animation_io.read_pc2(bpy.path.abspath(modifier.filepath))
    check(written.shape == (3, len(rest), 3), "with the source's 3 frames")
    check(np.abs(written[1] - positions(target, "Bend")).max() < 1e-5 and
          np.abs(written[2] - positions(target, "Twist")).max() < 1e-5,
          "each frame is the transfer of the source's frame (as the keys are)")
    source.modifiers.remove(source.modifiers["Baked"])


def base_motion(rest, key, base):
    """(how far the base's best rigid fit moves it, how far its farthest vertex moves)."""
    fit = addon.api.rigid_fit(rest[base], key[base])
    return (np.linalg.norm(rest[base] @ fit[:3, :3].T + fit[:3, 3] - rest[base], axis=1).max(),
            np.linalg.norm(key[base] - rest[base], axis=1).max())


def sleeve(source, thickness):
    """A bound bar over the lower half of the source, thickness times as wide, where it is."""
    bpy.ops.mesh.tetdeform_bar_add(cells=(4, 4, 8), size=(thickness, thickness, 2.0))
    obj = bpy.context.active_object
    obj.name = f"Sleeve {thickness}"
    obj.location = source.location
    scene.bind(obj, 'TETRAHEDRALIZE', quality=2.0, max_volume=0.002)
    obj.tetdeform_transfer.source = source
    obj.tetdeform_transfer.shape_key = "Bend"
    obj.tetdeform_transfer.correspondence = 'OVERLAP'
    return obj


def unanchored(source):
    print("transfer: without anchors the target stays where the source does (issue 19)")
    rest = positions(source)
    base = np.flatnonzero(rest[:, 2] < 1e-4)
    bent = positions(source, "Bend")
    check(np.abs(bent[base] - rest[base]).max() == 0.0, "the source's bend keeps its base")
    target = proportioned_copy(source, "Unanchored", 2.0)
    target.tetdeform.anchor_group = ""
    target.tetdeform_transfer.source = source
    target.tetdeform_transfer.shape_key = "Bend"
    transfer()
    target_rest, free = positions(target), positions(target, "Bend")
    check(target.tetdeform_transfer.stat_inverted == 0, "0 inverted tets")
    placement, farthest = base_motion(target_rest, free, base)
    top = np.flatnonzero(rest[:, 2] > 4 - 1e-4)
    target.tetdeform.anchor_group = "Bottom"
    transfer()
    turns = [tip_turn(target_rest, key, top) for key in (free, positions(target, "Bend"))]
    print(f"  2x thick, Same Topology: base placed within {placement:.2e}, farthest base vertex "
          f"{farthest:.2e} (length 4); tip turn {turns[0]:.1f} degrees, anchored {turns[1]:.1f}")
    check(placement < 1e-3 * 4 and farthest < 5e-3 * 4,
          "its base stays (within 1e-3 of the length; its own warp, not held flat, within 5e-3)")
    check(abs(turns[0] - turns[1]) < 1.0, "it bends as the anchored transfer does")
    ring = np.flatnonzero(np.abs(rest[:, 2] - 2.0) < 1e-4)
    source_turn = tip_turn(rest, bent, ring)
    # Outside the source (the 2x sleeve's base corners) its map is extrapolated to first order
    # from the nearest tet, off by about curvature x tet size x distance outside (1.3e-2 L).
    for thickness, bound in ((0.5, 1e-3), (2.0, 2e-2)):
        obj = sleeve(source, thickness)
        transfer()
        sleeve_rest, key = positions(obj), positions(obj, "Bend")
        check(obj.tetdeform_transfer.stat_inverted == 0, "0 inverted tets")
        sleeve_base = np.flatnonzero(sleeve_rest[:, 2] < 1e-4)
        _placement, moved = base_motion(sleeve_rest, key, sleeve_base)
        sleeve_top = np.flatnonzero(sleeve_rest[:, 2] > 2 - 1e-4)
        turn = tip_turn(sleeve_rest, key, sleeve_top)
        shift = np.linalg.norm(key[sleeve_top].mean(axis=0) - bent[ring].mean(axis=0))
        print(f"  sleeve {thickness}x, Overlap ({obj.tetdeform_transfer.stat_unmatched} of "
              f"{obj.tetdeform_transfer.stat_tets} tets outside): base moved {moved:.2e}; top "
              f"turned {turn:.2f} degrees, off the source's middle by {shift:.2e} "
              f"(source {source_turn:.2f} there)")
        check(moved < bound * 4, f"the {thickness}x sleeve's base stays (within {bound:g} L)")
        # The source's map is its tets' piecewise linear one: about 1e-2 off the exact bend.
        check(shift < 1e-2 * 4 and abs(turn - source_turn) < 1.0,
              "its top follows the source's middle")


def overlap():
    print("transfer: Suzanne's key (voxel cage) to a subdivided Suzanne by overlap")
    scene.clear_scene()
    suzanne, empty = scene.suzanne_scene()
    scene.solve(suzanne)
    suzanne.data.shape_keys.key_blocks["TetDeform"].name = "Ear Up"
    rest = positions(suzanne)
    ear = np.flatnonzero(rest[:, 0] > 0.9)
    source_move = (positions(suzanne, "Ear Up")[ear] - rest[ear]).mean(axis=0)
    bpy.ops.mesh.primitive_monkey_add()
    dense = bpy.context.active_object
    dense.name = "Dense"
    dense.modifiers.new("Subdivision", 'SUBSURF').levels = 1
    bpy.ops.object.modifier_apply(modifier="Subdivision")
    scene.bind(dense, 'VOXEL_CAGE', cage_resolution=16)
    dense.tetdeform_transfer.source = suzanne
    dense.tetdeform_transfer.correspondence = 'OVERLAP'
    transfer()
    dense_rest = positions(dense)
    dense_ear = np.flatnonzero(dense_rest[:, 0] > 0.9)
    move = (positions(dense, "Ear Up")[dense_ear] - dense_rest[dense_ear]).mean(axis=0)
    print(f"  ear moved {np.round(move, 3)} (source {np.round(source_move, 3)})")
    check(np.linalg.norm(move - source_move) < 0.1 * np.linalg.norm(source_move),
          "the dense Suzanne's ear moves as the source's did (within 10%)")
    check(dense.tetdeform_transfer.stat_unmatched < dense.tetdeform_transfer.stat_tets,
          f"{dense.tetdeform_transfer.stat_unmatched} unmatched target tets reported")
    return suzanne, dense


def errors(suzanne, dense):
    print("transfer: the errors")
    settings = dense.tetdeform_transfer
    settings.source = None
    expect_error(transfer, "pick the source")
    settings.source = dense
    expect_error(transfer, "another object")
    settings.source = suzanne
    settings.shape_key = "Nowhere"
    expect_error(transfer, "does not exist")
    settings.shape_key = ""
    settings.correspondence = 'COMPATIBLE'
    expect_error(transfer, "bound as a Mesh")  # Suzanne is a cage bind
    dense.location.x += 50.0
    bpy.context.view_layer.update()
    settings.correspondence = 'OVERLAP'
    keys_before = [k.name for k in dense.data.shape_keys.key_blocks]
    expect_error(transfer, "do not overlap")
    check([k.name for k in dense.data.shape_keys.key_blocks] == keys_before,
          "nothing was written")
    scene.clear_scene()
    source = bar_with_keys()
    bpy.ops.mesh.tetdeform_bar_add(cells=(2, 2, 8), size=(1.0, 1.0, 4.0))
    other = bpy.context.active_object
    other.tetdeform_transfer.source = source
    expect_error(transfer, "topology")


source = compatible()
all_keys(source)
point_cache(source)
unanchored(source)
suzanne, dense = overlap()
errors(suzanne, dense)
print("test_transfer: all passed")
