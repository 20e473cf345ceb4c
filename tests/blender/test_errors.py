"""Every problem the user can cause is reported with a message saying what to do, and leaves
the object as it was."""
import os
import sys

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import support  # noqa: E402
from support import check, expect_error, scene  # noqa: E402

solve, bind = bpy.ops.object.tetdeform_solve, bpy.ops.object.tetdeform_bind


def fresh_bar():
    scene.clear_scene()
    bar, empty = scene.bar_scene(degrees=45)
    return bar, empty


def binding_errors():
    print("errors: binding")
    bpy.ops.mesh.primitive_monkey_add()
    monkey = bpy.context.active_object
    expect_error(solve, "not bound")
    expect_error(bind, "cage")  # open mesh bound as a mesh
    monkey.tetdeform.bind_mode = 'CAGE_OBJECT'
    expect_error(bind, "choose the cage object")
    monkey.tetdeform.cage_object = monkey
    expect_error(bind, "another object")
    bpy.ops.mesh.primitive_plane_add()
    monkey.tetdeform.cage_object = bpy.context.active_object
    scene.activate(monkey)
    expect_error(bind, "closed")  # the cage itself is open


def group_errors(bar):
    print("errors: vertex groups")
    settings = bar.tetdeform
    settings.anchor_group = "Nowhere"
    expect_error(solve, "does not exist")
    bar.vertex_groups.new(name="Nothing")
    settings.anchor_group = "Nothing"
    expect_error(solve, "is empty")
    settings.anchor_group = "Top"
    expect_error(solve, "both")  # anchors and handle overlap
    settings.anchor_group = "Bottom"
    settings.handles[0].vertex_group = ""
    expect_error(solve, "has no vertex group")
    settings.handles[0].vertex_group = "Top"
    control = settings.handles[0].control
    settings.handles[0].control = None
    expect_error(solve, "no control object")
    settings.handles[0].control = control
    settings.handles.remove(0)
    expect_error(solve, "no handles")
    handle = settings.handles.add()
    handle.vertex_group, handle.control = "Top", control


def shape_key_errors(bar):
    print("errors: shape key handles")
    settings = bar.tetdeform
    settings.handle_shape_key = "Pose"
    expect_error(solve, "does not exist")
    bar.shape_key_add(name="Basis", from_mix=False)
    bar.shape_key_add(name="Pose", from_mix=False)
    expect_error(solve, "no vertex is moved")
    settings.handle_shape_key = "Basis"
    expect_error(solve, "another key")
    settings.handle_shape_key = ""
    settings.result_shape_key = "Basis"
    expect_error(solve, "result shape key name")
    settings.result_shape_key = "TetDeform"


def unreachable(bar, empty):
    print("errors: mirrored control, unreachable target, limits")
    keys_before = bar.data.shape_keys.key_blocks.keys()
    # Mirroring a solid block of handle vertices would invert its tets: said before solving.
    scene.vertex_group(bar, "TopBlock", lambda co: co.z > scene.BAR_SIZE[2] - 0.6)
    bar.tetdeform.handles[0].vertex_group = "TopBlock"
    empty.scale.x = -1.0
    expect_error(solve, "mirrored")
    empty.scale.x = 1.0
    bpy.context.view_layer.update()
    empty.matrix_world = scene.bar_bend_matrix(bar, 90)  # 45 degrees on from its rest pose
    bar.tetdeform.max_iterations = 1
    expect_error(solve, "Max Iterations (1)")
    bar.tetdeform.max_iterations = 200
    bar.tetdeform.time_limit = 1e-6
    expect_error(solve, "Time Limit")
    bar.tetdeform.time_limit = 0.0
    # A shape key that mirrors the solid top block: its tets would have to turn inside out.
    flip = bar.shape_key_add(name="Flip", from_mix=False)
    block = support.helpers.vertex_group_members(bar, "TopBlock")
    for v in block:
        flip.data[v].co.x = -flip.data[v].co.x
    bar.tetdeform.handles.clear()
    bar.tetdeform.handle_shape_key = "Flip"
    bar.tetdeform.max_iterations = 60
    expect_error(solve, "unreachable")
    check(bar.data.shape_keys.key_blocks.keys() == keys_before + ["Flip"],
          "no result key was written")


def stale(bar):
    print("errors: stale bind")
    mesh = bar.data
    mesh.vertices[0].co.x += 0.01
    expect_error(solve, "stale")
    mesh.vertices[0].co.x -= 0.01
    mesh.vertices.add(1)
    expect_error(solve, "stale")


scene.clear_scene()
binding_errors()
bar, empty = fresh_bar()
group_errors(bar)
shape_key_errors(bar)
unreachable(bar, empty)
stale(bar)
print("test_errors: all passed")
