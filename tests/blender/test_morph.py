"""Morph: the bar from Basis to a twist made by Blender's Simple Deform modifier (applied as a
shape key), then Basis -> twist -> bend as one sequence, and Suzanne in a voxel cage to a key.
The slider (the object's custom property) shows at each sample value exactly the solved
in-between (every one flip-free) and crossfades linearly between them; the drivers are simple
expressions and still play after saving and reloading; the endpoints of a cage morph are the
shapes themselves; morphing again replaces the in-betweens; the errors. Those run with fixed
in-betweens (Crossfade Tolerance 0). With the defaults, a 360 degree twist of a 1 x 1 x 7 bar:
the keyed slider played over 200 frames keeps the volume within the tolerance of the morph
solved at each frame's value, inverts no tet and turns without a pop."""
import os
import sys
import tempfile

import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import support  # noqa: E402
from support import addon, check, common, expect_error, positions, scene, stored_bind  # noqa: E402

animation_io, morph = addon.animation_io, addon.morph
NAME = morph.DEFAULT_NAME
TMP = tempfile.mkdtemp(prefix="tetdeform_morph_")


def set_targets(obj, names, inbetweens, tolerance=0.0):
    settings = obj.tetdeform_morph
    settings.crossfade_tolerance = tolerance
    settings.targets.clear()
    for name in names:
        target = settings.targets.add()
        target.kind = 'KEY' if isinstance(name, str) else 'OBJECT'
        if isinstance(name, str):
            target.shape_key = name
        else:
            target.object = name
    settings.inbetweens = inbetweens


def reference(obj, shapes, inbetweens, anchors=None, outcome_too=False):
    """The morph solved here with obj's settings: per sample the object-space points, every
    sample flip-free (with outcome_too also the MorphOutcome and the solve's frame)."""
    tet_mesh, embedding, _rest = stored_bind.load_current_bind(obj)
    frame = common.solve_frame(obj)
    mesh = frame.tet_mesh(tet_mesh)
    settings = obj.tetdeform_morph
    problem = morph.MorphProblem(mesh, embedding, [frame.points(p) for p in shapes], anchors,
                                 inbetweens, True, obj.tetdeform.metric.lower(),
                                 volume_stiffness=obj.tetdeform.volume_stiffness,
                                 crossfade_tolerance=settings.crossfade_tolerance / 100,
                                 max_inbetweens=settings.max_inbetweens)
    outcome = problem.solve()
    check(outcome.complete, f"{len(outcome.sequence.samples)} samples solved")
    for number, positions_ in enumerate(outcome.sequence.positions):
        quality = addon.metrics(mesh, positions_)
        assert quality["inverted"] == 0 and quality["min_det"] > 0, (number, quality)
    print(f"  ok, every sample has 0 inverted tets (min det J "
          f"{min(addon.metrics(mesh, p)['min_det'] for p in outcome.sequence.positions):.3f})")
    points = [frame.object_points(outcome.points(j)) for j in range(len(outcome.sequence.samples))]
    return (points, outcome, frame) if outcome_too else points


def set_slider(obj, value):
    """What the slider in the UI does: set the property and tag the object for evaluation."""
    obj[NAME] = value
    obj.update_tag()


def slider_shows(obj, expected, what, tolerance=1e-5):
    """At slider j/N the evaluated mesh is sample j; halfway, the mean of its neighbours."""
    intervals = len(expected) - 1
    worst = 0.0
    for j, points in enumerate(expected):
        set_slider(obj, j / intervals)
        worst = max(worst, np.abs(animation_io.evaluated_positions(bpy.context, obj)
                                  - points).max())
    check(worst < tolerance, f"{what}: at each sample value the mesh is the solved in-between "
                             f"(worst {worst:.2e})")
    set_slider(obj, 0.5 / intervals)
    halfway = np.abs(animation_io.evaluated_positions(bpy.context, obj)
                     - 0.5 * (expected[0] + expected[1])).max()
    check(halfway < tolerance, f"{what}: between samples the neighbours crossfade linearly")
    set_slider(obj, 0.0)


def bar_twist():
    print("morph: the bar from Basis to a Simple Deform twist")
    scene.clear_scene()
    bar, _empty = scene.bar_scene(degrees=0)
    rest = positions(bar)
    twist = scene.simple_deform_key(bar, 'TWIST', 120)
    set_targets(bar, [twist], inbetweens=3)
    scene.activate(bar)
    bpy.ops.object.tetdeform_morph()
    names = animation_io.owned_keys(bar, NAME)
    check(names == [f"{NAME} {j:03d}" for j in range(1, 5)], "4 in-between keys (Basis is 0)")
    check(NAME in bar.keys() and bar.id_properties_ui(NAME).as_dict()["max"] == 1.0,
          "the slider is a custom property 0..1")
    drivers = bar.data.shape_keys.animation_data.drivers
    check(len(drivers) == 4 and all(d.driver.is_simple_expression for d in drivers),
          "one driver per key, all simple expressions (no Python needed)")
    expected = reference(bar, [rest, positions(bar, twist)], 3)
    check(np.abs(expected[-1] - positions(bar, twist)).max() < 1e-6, "sample 1 is the twist")
    slider_shows(bar, expected, "twist")
    check(np.array_equal(positions(bar), rest), "the mesh is unchanged")
    s = bar.tetdeform_morph
    check(s.stat_inverted == 0 and s.stat_min_det > 0 and s.stat_samples == 5,
          f"the panel's figures: 5 samples, min det J {s.stat_min_det:.3f}")
    return bar, rest, twist, expected


def keyed_slider_plays(bar, expected):
    print("morph: the slider keyed on frames 1..5 plays the in-betweens; save and reload")
    for frame, j in ((1, 0), (5, 4)):
        bar[NAME] = j / 4
        bar.keyframe_insert(f'["{NAME}"]', frame=frame)
    for point in scene.fcurves(bar)[0].keyframe_points:
        point.interpolation = 'LINEAR'
    path = os.path.join(TMP, "morph.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    bpy.ops.wm.open_mainfile(filepath=path)
    bar = bpy.data.objects["Bar"]
    worst = 0.0
    for frame in range(1, 6):
        bpy.context.scene.frame_set(frame)
        worst = max(worst, np.abs(animation_io.evaluated_positions(bpy.context, bar)
                                  - expected[frame - 1]).max())
    check(worst < 1e-5, f"after reloading, frame f shows sample f - 1 (worst {worst:.2e})")
    bar.animation_data_clear()
    return bar


def chain(bar, rest, twist):
    print("morph: Basis -> twist -> bend is one sequence; morphing again replaces the keys")
    bend = scene.simple_deform_key(bar, 'BEND', 60, axis='Y')
    set_targets(bar, [twist, bend], inbetweens=2)
    before = len(bar.data.shape_keys.key_blocks) - len(animation_io.owned_keys(bar, NAME))
    scene.activate(bar)
    bpy.ops.object.tetdeform_morph()
    names = animation_io.owned_keys(bar, NAME)
    check(len(names) == 6 and len(bar.data.shape_keys.key_blocks) == before + 6,
          "the 4 old in-betweens were replaced by 6 (2 segments of 3)")
    check(len(bar.data.shape_keys.animation_data.drivers) == 6, "and so were their drivers")
    expected = reference(bar, [rest, positions(bar, twist), positions(bar, bend)], 2)
    check(np.abs(expected[3] - positions(bar, twist)).max() < 1e-6
          and np.abs(expected[6] - positions(bar, bend)).max() < 1e-6,
          "the states are met exactly at 0.5 and 1")
    slider_shows(bar, expected, "chain")


def to_object(bar, rest, twist):
    print("morph: to an object of the same topology; one that differs is refused")
    copy = bar.copy()
    copy.data = bar.data.copy()
    copy.shape_key_clear()
    copy.data.vertices.foreach_set("co", positions(bar, twist).astype(np.float32).ravel())
    bpy.context.collection.objects.link(copy)
    set_targets(bar, [copy], inbetweens=1)
    scene.activate(bar)
    bpy.ops.object.tetdeform_morph()
    set_slider(bar, 1.0)
    check(np.abs(animation_io.evaluated_positions(bpy.context, bar)
                 - positions(bar, twist)).max() < 1e-5, "slider 1 is the object's shape")
    bpy.ops.mesh.primitive_cube_add()
    set_targets(bar, [bpy.context.active_object], inbetweens=1)
    scene.activate(bar)
    expect_error(bpy.ops.object.tetdeform_morph, "topology")


def anchored(bar, rest, twist):
    print("morph: anchors hold the bottom (which the twist leaves in place) in every sample; "
          "the Solve panel's IMR and Volume Stiffness are the morph's")
    set_targets(bar, [twist], inbetweens=3)
    bar.tetdeform_morph.anchor_group = "Bottom"
    bar.tetdeform.metric, bar.tetdeform.volume_stiffness = 'IMR', 4.0
    scene.activate(bar)
    bpy.ops.object.tetdeform_morph()
    bottom = support.helpers.vertex_group_members(bar, "Bottom")
    expected = reference(bar, [rest, positions(bar, twist)], 3, anchors=bottom)
    check(max(np.abs(points[bottom] - rest[bottom]).max() for points in expected) < 1e-6,
          "the anchored bottom stays in every sample")
    slider_shows(bar, expected, "anchored")
    bar.tetdeform_morph.anchor_group = ""
    bar.tetdeform.metric, bar.tetdeform.volume_stiffness = 'LSD', 0.0


def errors(bar, twist):
    print("morph: errors")
    keys = len(animation_io.owned_keys(bar, NAME))
    set_targets(bar, [], inbetweens=1)
    expect_error(bpy.ops.object.tetdeform_morph, "no to shape")
    set_targets(bar, ["Missing"], inbetweens=1)
    expect_error(bpy.ops.object.tetdeform_morph, "does not exist")
    set_targets(bar, [f"{NAME} 001"], inbetweens=1)
    expect_error(bpy.ops.object.tetdeform_morph, "own in-between")
    set_targets(bar, [twist], inbetweens=8, tolerance=1.0)
    bar.tetdeform_morph.max_inbetweens = 4
    expect_error(bpy.ops.object.tetdeform_morph, "Max In-betweens (4) is below")
    bar.tetdeform_morph.property_unset("max_inbetweens")
    bar.tetdeform.metric = 'ARAP'
    expect_error(bpy.ops.object.tetdeform_morph, "LSD or IMR")
    bar.tetdeform.metric = 'LSD'
    check(len(animation_io.owned_keys(bar, NAME)) == keys, "nothing was changed by the refusals")


def suzanne():
    print("morph: Suzanne in a voxel cage to a key; the endpoints are exact")
    scene.clear_scene()
    suzanne, _empty = scene.suzanne_scene()
    rest = positions(suzanne)
    twist = scene.simple_deform_key(suzanne, 'TWIST', 50, axis='Y')
    set_targets(suzanne, [twist], inbetweens=3)
    scene.activate(suzanne)
    bpy.ops.object.tetdeform_morph()
    check(suzanne.tetdeform_morph.stat_residual > 0, "the cage does not fit the key by itself "
          f"(residual {suzanne.tetdeform_morph.stat_residual:.3g}), the residual is blended in")
    expected = reference(suzanne, [rest, positions(suzanne, twist)], 3)
    check(np.abs(expected[-1] - positions(suzanne, twist)).max() < 1e-6, "sample 1 is the key")
    check(np.abs(expected[0] - rest).max() < 1e-6, "sample 0 is the rest shape")
    slider_shows(suzanne, expected, "suzanne")


def scrub_360():
    print("morph: a 360 degree twist with the defaults, its keyed slider played over 200 frames")
    scene.clear_scene()
    bpy.ops.mesh.tetdeform_bar_add(cells=(3, 3, 21), size=(1.0, 1.0, 7.0))
    bar = bpy.context.active_object
    scene.bind(bar, 'TETRAHEDRALIZE', quality=2.0)
    rest = positions(bar)
    twist = scene.simple_deform_key(bar, 'TWIST', 360)
    bar.tetdeform_morph.property_unset("crossfade_tolerance")
    bar.tetdeform_morph.property_unset("inbetweens")
    settings = bar.tetdeform_morph
    settings.targets.clear()
    settings.targets.add().shape_key = twist
    scene.activate(bar)
    bpy.ops.object.tetdeform_morph()
    tolerance = settings.crossfade_tolerance / 100
    check(settings.stat_checked and settings.stat_crossfade_met and settings.stat_added > 0,
          f"{settings.stat_added} in-betweens added to the 7 asked for; the panel says the "
          f"crossfade is within {settings.crossfade_tolerance}% (worst tet "
          f"{100 * settings.stat_crossfade_tet:.2f}%, volume "
          f"{100 * settings.stat_crossfade_volume:.2f}%)")
    expected, outcome, frame = reference(bar, [rest, positions(bar, twist)], 7, outcome_too=True)
    values = outcome.sequence.samples
    check(len(animation_io.owned_keys(bar, NAME)) == len(values) - 1,
          f"{len(values) - 1} keys, one per sample past Basis")
    frames = 200
    bar[NAME] = 0.0
    bar.keyframe_insert(f'["{NAME}"]', frame=1)
    bar[NAME] = 1.0
    bar.keyframe_insert(f'["{NAME}"]', frame=frames)
    for point in scene.fcurves(bar)[0].keyframe_points:
        point.interpolation = 'LINEAR'
    problem, states = outcome.problem, outcome.states
    mesh, tets = problem.mesh, problem.mesh.tets
    count = len(rest)

    def volumes(X):
        edges = X[tets[:, 1:]] - X[tets[:, :1]]
        return np.linalg.det(edges)

    played, worst_volume, worst_tet, inverted, shown = [], 0.0, 0.0, 0, 0.0
    for f in range(1, frames + 1):
        bpy.context.scene.frame_set(f)
        seen = animation_io.evaluated_positions(bpy.context, bar)
        played.append(seen)
        v = (f - 1) / (frames - 1)
        j = min(int(np.searchsorted(values, v, side="right")) - 1, len(values) - 2)
        w = (v - values[j]) / (values[j + 1] - values[j])
        crossfade = (1 - w) * outcome.sequence.positions[j] + w * outcome.sequence.positions[j + 1]
        shown = max(shown, np.abs(frame.object_points(crossfade[:count]) - seen).max())
        nearer = outcome.sequence.positions[j if w < 0.5 else j + 1]
        solved = addon.interpolate(mesh, states, [1 - v, v], start=nearer,
                                   volume_stiffness=problem.volume_stiffness).positions
        c, x = volumes(crossfade), volumes(solved)
        inverted += int((c <= 0).sum())
        worst_tet = max(worst_tet, float(np.max(np.abs(c - x) / x)))
        worst_volume = max(worst_volume, abs(c.sum() - x.sum()) / x.sum())
    check(shown < 1e-4, f"each frame shows the crossfade of its two in-betweens (worst "
                        f"{shown:.1e})")
    check(inverted == 0, "no tet is inverted on any of the 200 frames")
    check(worst_volume <= tolerance, f"the volume stays within {100 * tolerance:.0f}% of the "
                                     f"solved morph on every frame (worst "
                                     f"{100 * worst_volume:.2f}%; tets: {100 * worst_tet:.2f}%)")
    check(worst_tet <= 1.5 * tolerance, "and each tet's volume within 1.5 times that (the "
                                        "refinement checks gap middles)")
    # The whole body's motion between frames: the rotation of its best rigid fit and the largest
    # vertex step, against their medians (a pop is one frame far above the rest).
    turns, moves = [], []
    for a, b in zip(played, played[1:]):
        p, q = a - a.mean(axis=0), b - b.mean(axis=0)
        u, _s, vt = np.linalg.svd(p.T @ q)
        r = vt.T @ np.diag([1, 1, np.sign(np.linalg.det(vt.T @ u.T))]) @ u.T
        turns.append(np.degrees(np.arccos(np.clip((np.trace(r) - 1) / 2, -1, 1))))
        moves.append(np.abs(b - a).max())
    check(max(turns) <= 1.5 * np.median(turns) + 5.0,
          f"no pop: the body turns at most {max(turns):.2f} degrees a frame (median "
          f"{np.median(turns):.2f})")
    check(max(moves) <= 1.5 * np.median(moves) + 0.01,
          f"and no vertex jumps: at most {max(moves):.4f} a frame (median {np.median(moves):.4f})")
    bpy.context.scene.frame_set(frames)
    check(np.abs(animation_io.evaluated_positions(bpy.context, bar)
                 - positions(bar, twist)).max() < 1e-5, "the last frame is the twist key")


bar, rest, twist, expected = bar_twist()
bar = keyed_slider_plays(bar, expected)
chain(bar, rest, twist)
to_object(bar, rest, twist)
anchored(bar, rest, twist)
errors(bar, twist)
suzanne()
scrub_360()
print("test_morph: all passed")
