"""Characters in a Voxel Cage (issue 27, item 3): the rigged arm's elbow bent 110 degrees
through the default Voxel Cage reaches, flip-free, with the hand where the bone puts it on the
evaluated mesh; an unreachable cage solve names the setting that helps (Resolution)."""
import os
import sys
import types

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import character  # noqa: E402
from support import addon, check, scene  # noqa: E402

# The evaluated mesh is float32: what shows is the solve to this.
SHOWN_TOLERANCE = 1e-4


def elbow_in_the_default_cage():
    print("characters in a cage: the elbow bent 110 degrees through the default Voxel Cage")
    body, armature = character.arm_scene(scene, painted=True)
    default = type(body.tetdeform).bl_rna.properties["cage_resolution"].default
    scene.bind(body, 'VOXEL_CAGE')
    kind, mesh, embedding, _count = addon.helpers.load_bind(body)
    check(kind == 'VOXEL_CAGE' and body.tetdeform.cage_resolution == default,
          f"bound in the default Voxel Cage (Resolution {default}, {mesh.num_tets} tets)")
    character.pose(armature, "Lower", 110)
    scene.solve(body)
    s = body.tetdeform
    check(s.stat_status == "converged" and s.stat_inverted == 0,
          f"110 degrees: {s.stat_status}, {s.stat_inverted} inverted tets, "
          f"{s.stat_iterations} iterations")
    members, expected = character.where_the_bone_puts(body, "Hand")
    error = float(np.linalg.norm(scene.evaluated_positions(body)[members] - expected,
                                 axis=1).max())
    check(error < SHOWN_TOLERANCE, f"the shown hand is {error:.2e} from where the bone puts it")


def unreachable_names_resolution():
    print("characters in a cage: an unreachable cage solve says to raise Resolution")
    stats = {"status": "unreachable", "message": "the step fell below 1e-12",
             "handle_error": 0.3, "iterations": 40}
    for embedding, says in ((object(), "raise Resolution"), (None, "bind with more tets")):
        result = types.SimpleNamespace(stats=stats, ok=False,
                                       problem=types.SimpleNamespace(embedding=embedding,
                                                                     options=None))
        try:
            addon.results.check_result(result)
            message = ""
        except addon.common.UserError as error:
            message = str(error)
        check(says in message, f"{'cage' if embedding else 'mesh'} bind: '{message}'")


elbow_in_the_default_cage()
unreachable_names_resolution()
print("test_character_cage: all passed")
