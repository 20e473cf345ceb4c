"""TetGen runs in the mesher child process: when it aborts or overruns its time inside Blender,
Blender reports it and lives on, the object stays unbound, and the next Bind works. The time it
may take is the Bind panel's Time Limit."""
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
    print("mesher: Bind stopped at the Time Limit of the Bind panel")
    scene.clear_scene()
    # ~16k triangles: TetGen needs seconds, 40 times the limit at least.
    bpy.ops.mesh.primitive_uv_sphere_add(segments=128, ring_count=64)
    obj = bpy.context.active_object
    obj.tetdeform.bind_time_limit = 0.05
    expect_error(bind, "did not finish filling 'Sphere' with tets within 0.05 s: raise Time "
                       "Limit in the Bind panel")
    check(not support.helpers.is_bound(obj), "the object stays unbound")
    obj.tetdeform.bind_time_limit = mesher.DEFAULT_TIME_LIMIT
    bind()
    check(support.helpers.is_bound(obj), "Bind works again with the default Time Limit "
                                         f"({mesher.DEFAULT_TIME_LIMIT:g} s)")


tetgen_assert()
time_limit_during_bind()
print("mesher isolation tests passed")
