"""Characters (issue 26, item 1): a mesh skinned by an Armature modifier. The solve is of what
shows (posed, after the modifier) and the result key is stored as a corrective, each vertex's
skinning map inverted, so that the evaluated mesh is the solved shape: the handle vertices
where their bone puts them, the anchors where the armature shows them, 0 inverted tets and the
volume Last Solve reports. Solve, Live, Bake to keys and to a point cache, dual quaternion
skinning, a rig moved as a whole, and the refusal of a modifier the key cannot be inverted
through; all measured on the evaluated mesh."""
import os
import sys
import tempfile

import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import character  # noqa: E402
import support  # noqa: E402
from support import addon, check, expect_error, positions, scene  # noqa: E402

skinning, live = addon.skinning, sys.modules["tetdeform.live"]
# The evaluated mesh is float32: what shows is the solve to this.
SHOWN_TOLERANCE = 1e-4


def shown(obj):
    return scene.evaluated_positions(obj)


def enclosed_volume(points, triangles):
    a, b, c = (points[triangles[:, i]] for i in range(3))
    return float(np.einsum('ij,ij->i', a, np.cross(b, c)).sum() / 6.0)


def check_shows_the_solve(obj, what, volume_ratio=None):
    """The evaluated mesh: handle vertices on the bone, anchors where the armature alone shows
    them, the shown tets flip-free (the solved interior with the shown surface), and the shown
    volume; returns the shown volume ratio."""
    now = shown(obj)
    members, expected = character.where_the_bone_puts(obj, "Hand")
    error = float(np.linalg.norm(now[members] - expected, axis=1).max())
    check(error < SHOWN_TOLERANCE, f"{what}: the shown hand is {error:.2e} from where the bone "
                                   "puts it")
    anchors = addon.helpers.vertex_group_members(obj, "Shoulder")
    skin = skinning.skin(obj)
    held = skin.apply(positions(obj)[anchors], anchors)
    error = float(np.linalg.norm(now[anchors] - held, axis=1).max())
    check(error < SHOWN_TOLERANCE, f"{what}: the shown shoulder is {error:.2e} from where the "
                                   "armature shows it")
    triangles = addon.helpers.triangles(obj.data)
    ratio = enclosed_volume(now, triangles) / enclosed_volume(positions(obj), triangles)
    if volume_ratio is not None:
        check(abs(ratio - volume_ratio) < 1e-3,
              f"{what}: the shown volume {ratio:.4f} is the reported {volume_ratio:.4f}")
    return ratio


def check_flip_free_shown(obj):
    """The tet mesh with the shown surface and the solve's interior has no inverted tet."""
    kind, mesh, _embedding, count = addon.helpers.load_bind(obj)
    s = obj.tetdeform
    result = obj.data.shape_keys.key_blocks[s.result_shape_key]
    check(result.value == 1.0, "the result key is on")
    interior = mesh.vertices.copy()
    # The interior: where the corrective solve put it is not stored; solve the stored key's
    # problem again to compare the surface it shows with what shows.
    problem = addon.gathering.gather(obj)
    solved = problem.solve()
    now = shown(obj)
    surface = problem.solve_frame.object_points(solved.points[:count])
    error = float(np.abs(surface - now).max())
    check(error < SHOWN_TOLERANCE, f"the shown mesh is the solve's surface ({error:.2e})")
    interior[:count] = problem.solve_frame.points(now)
    interior[count:] = solved.positions[count:]
    quality = addon.api.metrics(problem.mesh, interior, "lsd")
    check(quality["inverted"] == 0, f"0 inverted tets in what shows (min det J "
                                    f"{quality['min_det']:.3f})")


def solve_corrective():
    print("characters 1: Solve under the Armature modifier writes a corrective")
    body, armature = character.arm_scene(scene)
    rest = positions(body).copy()
    scene.activate(body)
    labels = [text for kind, text in support.draw_all(bpy.context) if kind == "label"]
    check("A corrective under 'Armature'" in labels, "the Solve panel says it writes a corrective")
    character.pose(armature, "Lower", 60)
    before = shown(body)
    scene.solve(body)
    support.check_solved(body, rest)
    s = body.tetdeform
    ratio = check_shows_the_solve(body, "Solve", s.stat_volume_ratio)
    print(f"  the shown volume ratio {ratio:.4f}; Last Solve {s.stat_volume_ratio:.4f}")
    check_flip_free_shown(body)
    moved = float(np.linalg.norm(shown(body) - before, axis=1).max())
    check(moved > 1e-3, f"the corrective changes what shows (by up to {moved:.3f})")
    scene.activate(body)
    expect_error(bpy.ops.object.tetdeform_handle_rest, "armature's rest pose")
    character.pose(armature, "Lower", 0)
    members, expected = character.where_the_bone_puts(body, "Hand")
    check(np.allclose(expected, rest[members]), "at rest the bone puts the hand at rest")
    return body, armature


def scrubbed_bake(body, armature, output):
    """Bakes an armature action (the Lower bone 0 -> 90 degrees over frames 1..5) and checks
    the evaluated mesh at every frame."""
    channel = armature.pose.bones["Lower"]
    for frame, degrees in ((1, 0.0), (5, 90.0)):
        character.pose(armature, "Lower", degrees)
        channel.keyframe_insert("rotation_euler", frame=frame)
    body.data.shape_keys.key_blocks[body.tetdeform.result_shape_key].value = 0.0
    context_scene = bpy.context.scene
    context_scene.frame_start, context_scene.frame_end = 1, 5
    scene.activate(body)
    body.tetdeform_bake.output = output
    if output == 'POINT_CACHE':
        body.tetdeform_bake.cache_file = os.path.join(tempfile.mkdtemp(), "arm.pc2")
    bpy.ops.object.tetdeform_bake()
    check(body.tetdeform_bake.stat_inverted == 0, f"{output}: 0 inverted tets")
    for frame in range(1, 6):
        context_scene.frame_set(frame)
        check_shows_the_solve(body, f"{output} frame {frame}")
    bpy.ops.object.tetdeform_bake_clear()
    armature.animation_data_clear()
    context_scene.frame_set(1)


def bake_corrective(body, armature):
    print("characters 1: Bake Handles over an armature action writes correctives per frame")
    scrubbed_bake(body, armature, 'KEYS')
    scrubbed_bake(body, armature, 'POINT_CACHE')


def live_corrective(body, armature):
    print("characters 1: Live follows the bone as a corrective")
    body.data.shape_keys.key_blocks[body.tetdeform.result_shape_key].value = 1.0
    session = live.LiveSession(body)
    for degrees in (20, 45):
        character.pose(armature, "Lower", degrees)
        for _ in range(200):
            session.update(0.05)
            if session.settled:
                break
        check(session.settled and not session.message, f"Live settled at {degrees} degrees")
        check_shows_the_solve(body, f"Live at {degrees} degrees")


def preserve_volume_and_moved_rig():
    print("characters 1: dual quaternion skinning, and the rig moved, scaled and turned")
    body, armature = character.arm_scene(scene)
    body.modifiers[0].use_deform_preserve_volume = True
    armature.location = (1.0, -2.0, 0.5)
    armature.rotation_euler = (0.3, 0.0, 1.1)
    armature.scale = (1.5, 1.5, 1.5)
    armature.pose.bones["Upper"].rotation_euler = (0.0, 0.4, 0.0)
    armature.pose.bones["Lower"].scale = (1.0, 1.2, 1.0)
    character.pose(armature, "Lower", 70, axis=2)
    character.pose(armature, "Lower", 50)
    scene.solve(body)
    check(body.tetdeform.stat_inverted == 0, "0 inverted tets")
    check_shows_the_solve(body, "Preserve Volume, moved rig", body.tetdeform.stat_volume_ratio)


def painted_elbow():
    print("characters 1: painted weights, the elbow bent 110 degrees")
    body, armature = character.arm_scene(scene, painted=True)
    character.pose(armature, "Lower", 110)
    scene.solve(body)
    check(body.tetdeform.stat_inverted == 0, "0 inverted tets")
    check_shows_the_solve(body, "painted, 110 degrees", body.tetdeform.stat_volume_ratio)
    check_flip_free_shown(body)


def refusals():
    print("characters 1: a modifier the key cannot be inverted through is refused before "
          "solving; one after the Armature modifier is not")
    body, armature = character.arm_scene(scene)
    character.pose(armature, "Lower", 40)
    mirror = body.modifiers.new("Mirror", 'MIRROR')
    bpy.ops.object.modifier_move_to_index(modifier="Mirror", index=0)
    expect_error(bpy.ops.object.tetdeform_solve, "comes before the Armature modifier")
    check(body.data.shape_keys is None, "nothing was written")
    labels = " ".join(text for kind, text in support.draw_all(bpy.context) if kind == "label")
    check("Mirror" in labels, "the Solve panel says why before Solve is pressed")
    body.modifiers.remove(mirror)
    body.modifiers.new("Subdivision", 'SUBSURF')
    scene.solve(body)
    check(body.tetdeform.stat_inverted == 0, "with Subdivision after the armature: solved")
    body.modifiers.remove(body.modifiers["Subdivision"])
    bpy.context.view_layer.update()
    check_shows_the_solve(body, "then without Subdivision")
    body.modifiers[0].use_bone_envelopes = True
    expect_error(bpy.ops.object.tetdeform_solve, "Bone Envelopes")
    body.modifiers[0].use_bone_envelopes = False
    armature.pose.bones["Lower"].scale = (0.0, 1.0, 1.0)
    bpy.context.view_layer.update()
    key = positions(body, body.tetdeform.result_shape_key).copy()
    expect_error(bpy.ops.object.tetdeform_solve, "flatten vertex")
    check(np.array_equal(positions(body, body.tetdeform.result_shape_key), key),
          "the result key is unchanged")


def main():
    body, armature = solve_corrective()
    bake_corrective(body, armature)
    live_corrective(body, armature)
    preserve_volume_and_moved_rig()
    painted_elbow()
    refusals()
    print("test_character: all passed")


main()
