"""Bind on several selected objects (each with its own settings, the active first, one failing
while the others are bound), and what the panel says a dense Mesh bind will cost before it is
made: its estimate of the tets against TetGen's count, and the button that switches to the
Voxel Cage. (The Time Limit reaching the mesher: test_mesher_isolation.py; Esc: the GUI suite.)
"""
import os
import sys

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import support  # noqa: E402
from support import check, draw_all, expect_error, scene  # noqa: E402

bind = bpy.ops.object.tetdeform_bind
binding, helpers = support.addon.binding, support.addon.helpers


def select(active, *others):
    scene.activate(active)
    for obj in others:
        obj.select_set(True)


def stored_in_order():
    """The names of the objects whose binds are stored, in the order they are stored."""
    names = []
    store = binding.store

    def recording(obj, bind_input, built):
        names.append(obj.name)
        return store(obj, bind_input, built)
    binding.store = recording
    return names, lambda: setattr(binding, "store", store)


def uv_sphere(name, segments, location=(0.0, 0.0, 0.0)):
    bpy.ops.mesh.primitive_uv_sphere_add(segments=segments, ring_count=segments // 2,
                                         location=location)
    obj = bpy.context.active_object
    obj.name = obj.data.name = name
    return obj


def several_objects():
    print("bind: every selected mesh object, each with its own settings, the active first")
    scene.clear_scene()
    bar, _empty = scene.bar_scene(degrees=0.0)
    helpers.remove_bind(bar)
    ball = uv_sphere("Ball", 32, location=(3.0, 0.0, 0.0))
    ball.tetdeform.bind_mode = 'VOXEL_CAGE'
    bpy.ops.object.empty_add(location=(-3.0, 0.0, 0.0))  # selected too, and not a mesh
    lamp = bpy.context.active_object
    select(ball, bar, lamp)
    names, restore = stored_in_order()
    try:
        check(bind() == {'FINISHED'}, "Bind with a sphere, a bar and an Empty selected finishes")
    finally:
        restore()
    check(names == ["Ball", "Bar"], f"both meshes are bound, the active first: {names}")
    check(helpers.bind_summary(ball)[0] == 'VOXEL_CAGE' and
          helpers.bind_summary(bar)[0] == 'TETRAHEDRALIZE', "each with its own Bind mode")
    for obj in (bar, ball):
        check(support.addon.stored_bind.bind_problem(obj) is None, f"'{obj.name}' binds are usable")
    alone = helpers.bind_summary(ball)[1]
    select(ball)
    bind()
    check(helpers.bind_summary(ball)[1] == alone, f"the sphere's cage is the one it gets alone "
                                                  f"({alone} tets)")

    print("bind: an object that cannot be bound is reported, the others are bound")
    bpy.ops.mesh.primitive_monkey_add(location=(0.0, 3.0, 0.0))
    monkey = bpy.context.active_object  # open: refused as a mesh
    for obj in (bar, ball):
        helpers.remove_bind(obj)
    select(monkey, bar, ball)
    expect_error(bind, "'Suzanne' cannot be filled with tets")
    check(not helpers.is_bound(monkey), "Suzanne stays unbound")
    check(helpers.is_bound(bar) and helpers.is_bound(ball), "the bar and the sphere are bound")

    print("bind: when none can be bound, nothing is")
    for obj in (bar, ball):
        helpers.remove_bind(obj)
    bar.data.vertices[0].co.x = float("nan")
    select(bar, monkey)
    expect_error(bind, "not a number")
    check(not helpers.is_bound(bar) and not helpers.is_bound(monkey), "neither is bound")

    print("bind: a selected cage object is the cage, not a mesh to bind")
    scene.clear_scene()
    ball = uv_sphere("Ball", 32)
    cage = uv_sphere("Cage", 8)
    cage.scale = (1.3, 1.3, 1.3)
    ball.tetdeform.bind_mode, ball.tetdeform.cage_object = 'CAGE_OBJECT', cage
    select(ball, cage)
    bind()
    check(helpers.is_bound(ball) and not helpers.is_bound(cage),
          "the sphere is bound in its cage, the cage itself is not bound")


def estimate():
    print("bind: the panel gives a dense mesh's cost before binding, and offers the cage")
    scene.clear_scene()
    small = uv_sphere("Small", 32)
    shown = draw_all(bpy.context)
    check(not any(kind == "prop_enum" for kind, _ in shown), "nothing for a 1k-triangle sphere")
    dense = uv_sphere("Dense", 256, location=(3.0, 0.0, 0.0))  # 65k triangles
    dense.tetdeform.bind_time_limit = 1800.0  # TetGen's seconds depend on the machine's load
    scene.activate(dense)
    shown = draw_all(bpy.context)
    sentence = " ".join(text for kind, text in shown if kind == "label" and text)
    check("tets: ~" in sentence and "to bind" in sentence and "to solve" in sentence
          and "A Voxel Cage binds in" in sentence, f"the panel says: {sentence}")
    check(("prop_enum", "bind_mode=VOXEL_CAGE") in shown, "with a button that sets Voxel Cage")
    check(("prop", "bind_time_limit") in shown, "and the Time Limit")
    expected = binding.MeshBindCost(dense).tets
    bind()
    made = helpers.bind_summary(dense)[1]
    check(abs(made / expected - 1) < 0.15, f"TetGen made {made} tets, {made / expected - 1:+.1%} "
                                           f"from the estimate of {expected:.0f}")
    dense.tetdeform.bind_mode = 'VOXEL_CAGE'
    check(not any(kind == "prop_enum" for kind, _ in draw_all(bpy.context)),
          "with Voxel Cage chosen the offer is gone")
    scene.activate(small)


several_objects()
estimate()
print("test_bind: all passed")
