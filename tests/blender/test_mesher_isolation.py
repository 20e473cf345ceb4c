"""TetGen runs in the mesher child process: when it aborts or overruns its time inside Blender,
Blender reports it and lives on, the object stays unbound, and the next Bind works."""
import os
import sys

import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import support  # noqa: E402
from support import check, expect_error, scene  # noqa: E402

bind = bpy.ops.object.tetdeform_bind
api, mesher = support.addon.api, support.addon.mesher


def tetgen_assert():
    print("mesher: a TetGen assert inside Blender")
    # A cube of side 1e150 (found by tests/fuzz): TetGen's point location fails an assert().
    V = 1e150 * np.array([[x, y, z] for z in (0, 1) for y in (0, 1) for x in (0, 1)], float)
    F = np.array([[0, 2, 3], [0, 3, 1], [4, 5, 7], [4, 7, 6], [0, 1, 5], [0, 5, 4], [2, 6, 7],
                  [2, 7, 3], [0, 4, 6], [0, 6, 2], [1, 3, 7], [1, 7, 5]])
    try:
        api.tetrahedralize(V, F, quality=1, max_relative_volume=0.1)
    except RuntimeError as error:
        check("TetGen crashed (SIGABRT" in str(error), f"reported: {str(error)[:70]}...")
    else:
        raise AssertionError("TetGen accepted the cube of side 1e150")


def time_limit_during_bind():
    print("mesher: Bind stopped at the time limit")
    scene.clear_scene()
    bpy.ops.mesh.primitive_uv_sphere_add()
    obj = bpy.context.active_object
    default = mesher.DEFAULT_TIME_LIMIT
    mesher.DEFAULT_TIME_LIMIT = 1e-3  # far less than TetGen needs for the sphere
    try:
        expect_error(bind, "did not finish within 0.001 s")
    finally:
        mesher.DEFAULT_TIME_LIMIT = default
    check(not support.helpers.is_bound(obj), "the object stays unbound")
    bind()
    check(support.helpers.is_bound(obj), "Bind works again afterwards")


tetgen_assert()
time_limit_during_bind()
print("mesher isolation tests passed")
