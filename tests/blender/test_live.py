"""Live editing's update path (live.LiveSession, what the modal operator runs each tick) in
blender -b: an Empty swept through a bend, the key following flip-free within the budget, the
settled shape equal to Solve's, a cage bind, and the refusals. The modal operator in a real
window is tests/gui/test_live_gui.py."""
import os
import sys

import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import support  # noqa: E402
from support import check, positions, scene  # noqa: E402

live = sys.modules["tetdeform.live"]
api = support.addon.api


def _inverted(obj, session):
    return api.metrics(session.problem.mesh, session.session.positions)["inverted"]


def sweep(bar, empty, live_session, steps, degrees, budget=0.025):
    """Moves the Empty through the bend in steps, one update each; returns the update stats."""
    stats = []
    for k in range(1, steps + 1):
        empty.matrix_world = scene.bar_bend_matrix(bar, degrees * k / steps)
        bpy.context.view_layer.update()
        stats.append(live_session.update(budget))
        assert _inverted(bar, live_session) == 0, f"update {k} inverted a tet"
    return stats


def settle(live_session, limit=500):
    for _ in range(limit):  # the idle update after the last iteration writes the figures
        live_session.update(0.025)
        if live_session.settled:
            return
    raise AssertionError("Live did not settle")


def mesh_bind_follows_and_settles_on_solve():
    print("live: a mesh bind follows a 90 degree sweep and settles on Solve's shape")
    scene.clear_scene()
    bar, empty = scene.bar_scene(degrees=0.0)
    rest = positions(bar)
    session = live.LiveSession(bar)
    stats = sweep(bar, empty, session, 30, 90.0)
    check(all(s["moved"] and s["iterations"] >= 1 for s in stats),
          "every update saw the move and iterated")
    check(sum(s["reached"] for s in stats) >= 20,
          f"{sum(s['reached'] for s in stats)} of 30 updates reached their targets in budget")
    following = positions(bar, "TetDeform")
    members, expected = support.expected_handle_positions(bar, 0, rest)
    check(np.abs(following[members] - expected).max() < 0.2, "the key follows the Empty")
    settle(session)
    check(session.settled and session.message == "", "settled, figures written")
    live_key = positions(bar, "TetDeform").copy()
    support.check_solved(bar, rest, volume_tolerance=0.01)
    median = np.median([s["seconds"] for s in stats])
    print(f"  median update {1e3 * median:.1f} ms (blender -b, {len(bar.data.vertices)} vertices)")
    scene.solve(bar)
    solved = positions(bar, "TetDeform")
    diagonal = np.linalg.norm(np.ptp(rest, axis=0))
    difference = np.linalg.norm(live_key - solved, axis=1).max() / diagonal
    # float32 keys: 1e-6 of the diagonal is about 10 ulps here.
    check(difference <= 1e-6, f"settled Live equals Solve: {difference:.2e} of the diagonal")
    check(np.array_equal(positions(bar, "Basis"), rest), "Basis untouched")


def idle_updates_do_nothing_once_settled():
    print("live: once settled, an update without a move does no work")
    scene.clear_scene()
    bar, empty = scene.bar_scene(degrees=30.0)
    session = live.LiveSession(bar)
    settle(session)
    before = positions(bar, "TetDeform").copy()
    stats = session.update(0.025)
    check(not stats["moved"] and stats["iterations"] == 0 and stats["done"], "idle update")
    check(np.array_equal(positions(bar, "TetDeform"), before), "the key is unchanged")


def a_jump_is_followed_over_several_updates():
    print("live: a 120 degree jump of the Empty is followed over several updates")
    scene.clear_scene()
    bar, empty = scene.bar_scene(degrees=0.0)
    session = live.LiveSession(bar)
    empty.matrix_world = scene.bar_bend_matrix(bar, 120.0)
    bpy.context.view_layer.update()
    updates = 0
    while True:
        stats = session.update(0.002)  # a tiny budget: one iteration per update
        updates += 1
        assert _inverted(bar, session) == 0, f"update {updates} inverted a tet"
        if stats["reached"] or updates > 400:
            break
    check(stats["reached"] and updates > 1, f"reached after {updates} flip-free updates")


def cage_bind_follows():
    print("live: a voxel-cage bind follows too")
    scene.clear_scene()
    bar, empty = scene.bar_scene(degrees=0.0)
    scene.bind(bar, 'VOXEL_CAGE', cage_resolution=6)
    rest = positions(bar)
    session = live.LiveSession(bar)
    check(session.problem.embedding is not None, "the problem is a cage problem")
    sweep(bar, empty, session, 10, 60.0)
    settle(session)
    live_key = positions(bar, "TetDeform").copy()
    scene.solve(bar)
    diagonal = np.linalg.norm(np.ptp(rest, axis=0))
    difference = np.linalg.norm(live_key - positions(bar, "TetDeform"), axis=1).max() / diagonal
    check(difference <= 1e-6, f"settled cage Live equals Solve: {difference:.2e}")


def learning_follows():
    print("live: with Learn from Examples the weights move with the shape")
    scene.clear_scene()
    bar, empty = scene.bar_scene(degrees=0.0)
    key = scene.simple_deform_key(bar, 'BEND', 60.0, axis='Y')
    bar.tetdeform_learning.use = True
    scene.activate(bar)
    bpy.ops.object.tetdeform_example_toggle(key=key)
    rest = positions(bar)
    session = live.LiveSession(bar)
    sweep(bar, empty, session, 10, 45.0)
    settle(session)
    check(session.message == "", "settled on a learned shape")
    live_key = positions(bar, "TetDeform").copy()
    live_weights = bar.tetdeform_learning.stat_weights
    scene.solve(bar)
    diagonal = np.linalg.norm(np.ptp(rest, axis=0))
    difference = np.linalg.norm(live_key - positions(bar, "TetDeform"), axis=1).max() / diagonal
    check(difference <= 1e-6, f"settled learning Live equals Solve: {difference:.2e}")
    check(live_weights == bar.tetdeform_learning.stat_weights,
          f"and so do the weights ({live_weights})")


def refusals():
    print("live: problems are reported like Solve's, and the operator needs a window")
    scene.clear_scene()
    bar, empty = scene.bar_scene(degrees=0.0)
    bar.tetdeform.anchor_group = "Missing"
    try:
        live.LiveSession(bar)
        raise AssertionError("a missing anchor group was accepted")
    except support.common.UserError as error:
        check("Missing" in str(error), f"refused: {error}")
    bar.tetdeform.anchor_group = "Bottom"
    session = live.LiveSession(bar)
    bpy.data.objects.remove(empty)
    try:
        session.update(0.025)
        raise AssertionError("a deleted control was accepted")
    except support.common.UserError as error:
        check("control" in str(error).lower(), f"refused: {error}")
    support.expect_error(bpy.ops.object.tetdeform_live, "needs a window")


mesh_bind_follows_and_settles_on_solve()
idle_updates_do_nothing_once_settled()
a_jump_is_followed_over_several_updates()
cage_bind_follows()
learning_follows()
refusals()
print("test_live: all passed")
