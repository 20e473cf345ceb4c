"""The add-on defects a new user found (issue 11), each as it was reported: object transforms,
NaN, stale binds in the panel, mirrored and deleted controls, weights, linked duplicates,
re-binding, absurd motion, small cages, Add Handle, Edit Mode. Each check failed before its fix."""
import math
import os
import sys

import bpy
import numpy as np
from mathutils import Matrix, Vector

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import support  # noqa: E402
from support import check, expect_error, positions, scene, stored_bind  # noqa: E402

helpers, operators = support.helpers, support.operators
solve, bind = bpy.ops.object.tetdeform_solve, bpy.ops.object.tetdeform_bind


def make_bar(name, size, scale=(1.0, 1.0, 1.0), rotation=(0.0, 0.0, 0.0), cells=(4, 4, 16)):
    """A bar of `size` with the given object scale and rotation, anchored at its bottom, bound
    as a mesh, with a handle on its top; returns (bar, empty)."""
    bpy.ops.mesh.tetdeform_bar_add(cells=cells, size=size)
    bar = bpy.context.active_object
    bar.name = name
    bar.scale, bar.rotation_euler = scale, rotation
    bpy.context.view_layer.update()
    scene.vertex_group(bar, "Bottom", lambda co: co.z < 1e-4 * size[2])
    scene.vertex_group(bar, "Top", lambda co: co.z > size[2] * (1 - 1e-4))
    scene.bind(bar, 'TETRAHEDRALIZE', quality=2.0, max_volume=0.0005)
    bar.tetdeform.anchor_group = "Bottom"
    empty = scene.add_handle(bar, "Top")
    return bar, empty


def world_result(obj, key=None):
    m = np.array(obj.matrix_world)
    return positions(obj, key) @ m[:3, :3].T + m[:3, 3]


def same_world_order(reference_rest, rest):
    """Indices putting the vertices of `rest` in the order of the same world points in
    `reference_rest` (a mirrored object lists them in another order)."""
    keys = {tuple(np.round(p, 5)): i for i, p in enumerate(rest)}
    return np.array([keys[tuple(np.round(p, 5))] for p in reference_rest])


def world_bend(top_world, length, degrees, axis):
    """A world matrix turning the top about `axis` ('X' or 'Y') along a circular bend."""
    angle = math.radians(degrees)
    radius = length / angle
    offset = Vector((radius * (1 - math.cos(angle)), 0.0, radius * math.sin(angle) - length))
    if axis == 'X':
        offset = Vector((0.0, -offset.x, offset.z))
    return (Matrix.Translation(top_world + offset) @ Matrix.Rotation(
        angle if axis == 'Y' else -angle, 4, axis) @ Matrix.Translation(-top_world))


def object_scale():
    print("defects 1: unapplied object scale, rotation and mirroring deform as applied ones")
    scene.clear_scene()
    cases = [("Applied", (1.0, 1.0, 4.0), (1.0, 1.0, 1.0), (0.0, 0.0, 0.0)),
             ("Scaled", (1.0, 1.0, 1.0), (1.0, 1.0, 4.0), (0.0, 0.0, 0.0)),
             ("Mirrored", (1.0, 1.0, 1.0), (-1.0, 1.0, 4.0), (0.0, 0.0, 0.0)),
             ("Rotated", (1.0, 1.0, 4.0), (1.0, 1.0, 1.0), (0.0, 0.0, math.pi / 2)),
             ("Squashed", (1.0, 1.0, 8.0), (1.0, 1.0, 0.5), (0.0, 0.0, 0.0))]
    for motion, degrees in (("bend", 90.0), ("twist", 90.0)):
        results = {}
        for name, size, scale, rotation in cases:
            bar, empty = make_bar(f"{name} {motion}", size, scale, rotation)
            rest = positions(bar)
            top = Vector((0.0, 0.0, 4.0))
            if motion == "bend":
                empty.matrix_world = world_bend(top, 4.0, degrees, 'Y') @ empty.matrix_world
            else:
                empty.matrix_world = (Matrix.Translation(top) @ Matrix.Rotation(
                    math.radians(degrees), 4, 'Z') @ Matrix.Translation(-top)
                    @ empty.matrix_world)
            # The paper's LSD: the tolerance below is the mirrored and rotated bars' other
            # TetGen tets under it (0.015). The volume term stiffens linear tets, which makes
            # the result depend more on the tets: 0.07 at the default 10 (README, the volume term).
            scene.solve(bar, volume_stiffness=0.0)
            support.check_solved(bar, rest)
            results[name] = (world_result(bar), world_result(bar, "TetDeform"),
                             bar.tetdeform.stat_volume_ratio)
        reference_rest, reference, volume = results["Applied"]
        for name, (world_rest, world, ratio) in results.items():
            world = world[same_world_order(reference_rest, world_rest)]
            difference = np.abs(world - reference).max()
            check(difference < 0.04 and abs(ratio - volume) < 0.005,
                  f"{motion}: '{name}' matches the applied bar (max world difference "
                  f"{difference:.2g}, volume ratio {ratio:.4f} against {volume:.4f})")


def arap_flip_free():
    print("defects 2: ARAP on a scaled bar with a twisted top inverts no tet")
    scene.clear_scene()
    bar, empty = make_bar("ARAP", (1.0, 1.0, 1.0), (1.0, 1.0, 4.0))
    rest = positions(bar)
    top = Vector((0.0, 0.0, 4.0))
    empty.matrix_world = (Matrix.Translation(top) @ Matrix.Rotation(math.radians(30), 4, 'Z')
                          @ Matrix.Translation(-top) @ empty.matrix_world)
    scene.solve(bar, metric='ARAP')
    support.check_solved(bar, rest)
    check(bar.tetdeform.stat_warning == "", "no warning for an ordinary ARAP edit")


def non_finite():
    print("defects 3: a NaN vertex after Bind is refused, naming the vertex")
    scene.clear_scene()
    bar, _empty = make_bar("NaN", (1.0, 1.0, 4.0))
    bar.data.vertices[100].co.x = float("nan")
    expect_error(solve, "Vertex 100")
    check(not bar.data.shape_keys or "TetDeform" not in bar.data.shape_keys.key_blocks,
          "no result key was written")
    problem = stored_bind.bind_problem_cached(bar)
    check(problem is not None and "Vertex 100" in problem, "the panel names the vertex too")
    expect_error(bind, "Vertex 100")


def stale_in_panel():
    print("defects 4: the panel says the bind is stale when vertices moved (same count)")
    scene.clear_scene()
    bar, _empty = make_bar("Stale", (1.0, 1.0, 4.0))
    check(stored_bind.bind_problem_cached(bar) is None, "a fresh bind is not stale")
    bar.data.vertices[3].co.z += 0.05
    problem = stored_bind.bind_problem_cached(bar)
    check(problem is not None and "stale" in problem, "a moved vertex makes it stale")
    bar.data.vertices[3].co.z -= 0.05
    check(stored_bind.bind_problem_cached(bar) is None, "moved back, it is fresh again")


def mirrored_control():
    print("defects 5: a mirrored control is refused, saying so")
    scene.clear_scene()
    bar, empty = make_bar("Mirror", (1.0, 1.0, 4.0))
    empty.scale.x = -1.0
    expect_error(solve, "mirrored")


def weights():
    print("defects 6: a handle vertex of weight 0.5 follows half of the control's motion")
    scene.clear_scene()
    bar, empty = make_bar("Weights", (1.0, 1.0, 4.0))
    rest = positions(bar)
    group = bar.vertex_groups["Top"]
    ring = [v.index for v in bar.data.vertices if abs(v.co.z - 3.75) < 1e-4]
    group.add(ring, 0.5, 'REPLACE')
    top = helpers.vertex_group_weights(bar, "Top")
    full = top[0][top[1] == 1.0]
    empty.matrix_world = Matrix.Translation((0.4, 0.0, 0.2)) @ empty.matrix_world
    scene.solve(bar)
    support.check_solved(bar, rest)
    result = positions(bar, "TetDeform")
    move = np.array([0.4, 0.0, 0.2])
    check(np.abs(result[full] - rest[full] - move).max() < 1e-5, "weight 1 moves all the way")
    check(np.abs(result[ring] - rest[ring] - 0.5 * move).max() < 1e-5,
          "weight 0.5 moves half the way")
    # A turn: a half-weighted vertex turns half as far about the handle's centre.
    top_centre = Vector((0.0, 0.0, 4.0))
    empty.matrix_world = (Matrix.Translation(top_centre) @ Matrix.Rotation(math.radians(60), 4, 'Z')
                          @ Matrix.Translation(-top_centre)
                          @ bar.tetdeform.handles[0].bind_matrix)
    scene.solve(bar)
    support.check_solved(bar, rest)
    result = positions(bar, "TetDeform")
    turned = np.degrees(np.arctan2(result[ring, 1], result[ring, 0]) -
                        np.arctan2(rest[ring, 1], rest[ring, 0]))
    turned = (turned + 180) % 360 - 180
    check(np.abs(turned - 30).max() < 1e-3, f"weight 0.5 turns 30 of 60 degrees "
                                            f"({turned.min():.4f}..{turned.max():.4f})")
    check(np.abs(np.linalg.norm(result[ring, :2], axis=1) -
                 np.linalg.norm(rest[ring, :2], axis=1)).max() < 1e-6,
          "and keeps its distance from the axis (no corner cut)")
    bar.vertex_groups["Bottom"].add([ring[0]], 0.3, 'REPLACE')
    members, weights_ = helpers.vertex_group_weights(bar, "Bottom")
    check(weights_.min() == np.float64(np.float32(0.3)), "an anchor vertex of weight 0.3 exists")
    bar.vertex_groups["Top"].remove([ring[0]])
    scene.solve(bar)
    result = positions(bar, "TetDeform")
    check(np.abs(result[ring[0]] - rest[ring[0]]).max() > 1e-3,
          "an anchor weight below 0.5 does not anchor")


def linked_duplicate():
    print("defects 7: a mesh shared by linked duplicates is refused with the hint")
    scene.clear_scene()
    bar, _empty = make_bar("Linked", (1.0, 1.0, 4.0))
    twin = bar.copy()
    bpy.context.collection.objects.link(twin)
    scene.activate(twin)
    expect_error(solve, "single user")
    scene.activate(bar)
    expect_error(solve, "single user")
    expect_error(bind, "single user")
    check(bar.data.shape_keys is None, "no shape key was written to the shared mesh")


def rebind_keeps_pose():
    print("defects 8: binding again keeps the handles' rest poses")
    scene.clear_scene()
    bar, empty = make_bar("Rebind", (1.0, 1.0, 4.0))
    empty.matrix_world = Matrix.Translation((0.5, 0.0, 0.0)) @ empty.matrix_world
    scene.solve(bar)
    first = positions(bar, "TetDeform").copy()
    bind_matrix = [list(row) for row in bar.tetdeform.handles[0].bind_matrix]
    bind()
    check([list(row) for row in bar.tetdeform.handles[0].bind_matrix] == bind_matrix,
          "the rest pose of the control is kept")
    scene.solve(bar)
    check(np.abs(positions(bar, "TetDeform") - first).max() < 1e-6, "the pose is solved again")
    bpy.ops.object.tetdeform_handle_rest()
    scene.solve(bar)
    check(np.abs(positions(bar, "TetDeform") - positions(bar)).max() < 1e-9,
          "Rest Pose makes the current pose the rest: the next solve is the rest shape")


def deleted_control():
    print("defects 9: a deleted control is treated as missing")
    scene.clear_scene()
    bar, empty = make_bar("Deleted", (1.0, 1.0, 4.0))
    name = empty.name
    bpy.ops.object.select_all(action='DESELECT')
    empty.select_set(True)
    bpy.context.view_layer.objects.active = empty
    bpy.ops.object.delete()
    check(bar.tetdeform.handles[0].control is None or
          not bar.tetdeform.handles[0].control.users_scene, f"'{name}' is in no scene")
    scene.activate(bar)
    expect_error(solve, "control")


def absurd_motion():
    print("defects 10: a motion far outside normal distortion is warned about")
    scene.clear_scene()
    bar, empty = make_bar("Absurd", (1.0, 1.0, 4.0))
    empty.matrix_world = Matrix.Translation((0.0, 0.0, 400.0)) @ empty.matrix_world
    bar.tetdeform.max_iterations = 400
    scene.solve(bar)
    warning = bar.tetdeform.stat_warning
    check("volume ratio" in warning or "stretch" in warning, f"warned: {warning}")
    check(bar.tetdeform.stat_inverted == 0, "and still no inverted tet")


def small_cage():
    print("defects 12: a cage smaller than the mesh is refused with a hint")
    scene.clear_scene()
    bpy.ops.mesh.primitive_monkey_add()
    suzanne = bpy.context.active_object
    bpy.ops.mesh.primitive_cube_add(size=0.6)
    cage = bpy.context.active_object
    scene.activate(suzanne)
    suzanne.tetdeform.bind_mode = 'CAGE_OBJECT'
    suzanne.tetdeform.cage_object = cage
    expect_error(bind, "enclose the whole mesh")
    check(not helpers.is_bound(suzanne), "nothing was bound")
    cage.scale = (3.0, 3.0, 3.0)
    bpy.context.view_layer.update()
    bind()
    check(helpers.is_bound(suzanne), "a cage around the mesh binds")


def add_handle_refusals():
    print("defects 13: Add Handle refuses no group, the anchor group and an empty group")
    scene.clear_scene()
    bpy.ops.mesh.tetdeform_bar_add(cells=(2, 2, 4), size=(1.0, 1.0, 2.0))
    bar = bpy.context.active_object
    expect_error(bpy.ops.object.tetdeform_handle_add, "no vertex group")
    scene.vertex_group(bar, "Bottom", lambda co: co.z < 1e-4)
    bar.tetdeform.anchor_group = "Bottom"
    expect_error(bpy.ops.object.tetdeform_handle_add, "anchors")
    bar.vertex_groups.new(name="Empty")
    expect_error(bpy.ops.object.tetdeform_handle_add, "is empty")
    check(len(bar.tetdeform.handles) == 0, "no half-made handle was added")


def edit_mode():
    print("defects 14: Solve and Bind give back Edit Mode, also when refused")
    scene.clear_scene()
    bar, empty = make_bar("Edit", (1.0, 1.0, 4.0))
    empty.matrix_world = Matrix.Translation((0.3, 0.0, 0.0)) @ empty.matrix_world
    bpy.ops.object.mode_set(mode='EDIT')
    solve()
    check(bar.mode == 'EDIT', "still in Edit Mode after Solve")
    bpy.ops.object.mode_set(mode='OBJECT')
    check("TetDeform" in bar.data.shape_keys.key_blocks, "the result key was written")
    bar.tetdeform.anchor_group = "Nowhere"
    bpy.ops.object.mode_set(mode='EDIT')
    expect_error(solve, "does not exist")
    check(bar.mode == 'EDIT', "still in Edit Mode after a refused Solve")
    bind()
    check(bar.mode == 'EDIT', "still in Edit Mode after Bind")
    bpy.ops.object.mode_set(mode='OBJECT')


object_scale()
arap_flip_free()
non_finite()
stale_in_panel()
mirrored_control()
weights()
linked_duplicate()
rebind_keeps_pose()
deleted_control()
absurd_motion()
small_cage()
add_handle_refusals()
edit_mode()
print("test_defects: all passed")
