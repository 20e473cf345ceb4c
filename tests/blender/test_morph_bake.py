"""Bake Morph: a bar morphed from Basis to a Simple Deform twist, its slider keyed from 0 on
frame 1 to 1 on the last frame (an eased Bezier), baked to keyed shape keys and to a PC2 point
cache. Played frame by frame, the evaluated mesh is the morph solved (td.morph_sequence, here)
at that frame's slider value, its tets (the baked surface and the solved interior) are flip-free
and its volume is within 1% of the blend of the shapes' volumes; the driven in-betweens are
muted while baked and Clear Morph Bake gives the driven morph back; rebaking replaces; a
cancelled bake and the refused inputs change nothing; an unanimated slider bakes its value;
Suzanne in a voxel cage bakes with the cage's residual blended in (the ends are the shapes)."""
import os
import sys
import tempfile
import time

import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import support  # noqa: E402
from support import addon, check, common, expect_error, positions, scene, stored_bind  # noqa: E402

animation_io, morph, morph_bake, shapes = (addon.animation_io, addon.morph, addon.morph_bake,
                                           addon.shapes)
NAME = morph.DEFAULT_NAME
PREFIX = morph_bake.bake_prefix(NAME)
FRAMES = list(range(1, 13))
TWIST_DEGREES = 120
TMP = tempfile.mkdtemp(prefix="tetdeform_morph_bake_")
# The bake and the reference solve the same samples, unless the bake adds some between (then
# both converge to the same minimum from different starts): relative to the bar's length.
TOLERANCE = 1e-5


def morphed_bar(location=None):
    """The bar (3 x 3 x 18 cubes, 1 x 1 x 6) with a 120 degree twist key, bound as a mesh, its
    bottom anchored in the morph; in a new scene, or added at location."""
    if location is None:
        scene.clear_scene()
    bpy.ops.mesh.tetdeform_bar_add(cells=(3, 3, 18), size=(1.0, 1.0, 6.0))
    bar = bpy.context.active_object
    if location is not None:
        bar.location = location
        bpy.context.view_layer.update()
    scene.vertex_group(bar, "Bottom", lambda co: co.z < 1e-4)
    scene.bind(bar, 'TETRAHEDRALIZE', quality=2.0, max_volume=0.002)
    twist = scene.simple_deform_key(bar, 'TWIST', TWIST_DEGREES)
    target = bar.tetdeform_morph.targets.add()
    target.shape_key = twist
    bar.tetdeform_morph.inbetweens = 3
    bar.tetdeform_morph.anchor_group = "Bottom"  # which the twist leaves in place
    # The paper's LSD, which the tolerances here are of: with the volume term (the default 10)
    # the samples stop further from the exact minimum (0.6 solved at once and through 0.2 and
    # 0.4 differ by 1.6e-5 instead of 7e-9); test_morph.py plays the default's morph.
    bar.tetdeform.volume_stiffness = 0.0
    scene.activate(bar)
    bpy.context.scene.frame_start, bpy.context.scene.frame_end = FRAMES[0], FRAMES[-1]
    return bar, twist


def key_slider(bar):
    """0 on the first frame, 1 on the last: Blender's default Bezier keys ease in and out."""
    for frame, value in ((FRAMES[0], 0.0), (FRAMES[-1], 1.0)):
        bar[NAME] = value
        bar.keyframe_insert(f'["{NAME}"]', frame=frame)
    curve = scene.fcurves(bar).find(f'["{NAME}"]')
    values = np.array([curve.evaluate(f) for f in FRAMES])
    check(values[1] < 0.5 / (len(FRAMES) - 1) and np.all(np.diff(values) > 0),
          f"the slider eases in ({values[1]:.4f} on frame 2, linear would be "
          f"{1 / (len(FRAMES) - 1):.4f})")
    return values


def state(bar):
    """Everything a refused or cancelled bake must leave alone."""
    keys = bar.data.shape_keys
    curves = scene.fcurves(keys) if keys is not None else None
    return ([(k.name, k.mute, k.value) for k in keys.key_blocks] if keys else [],
            [(m.name, m.type, m.show_viewport) for m in bar.modifiers],
            sorted(c.data_path for c in curves) if curves is not None else [],
            positions(bar).tobytes())


class Reference:
    """The morph solved here at given slider values: the tet states of Basis and the twist
    (mesh bind: td.compatible_state), td.morph_sequence at the sorted distinct values."""

    def __init__(self, bar, twist):
        object_mesh, _embedding, self.rest = stored_bind.load_current_bind(bar)
        self.frame = common.solve_frame(bar)
        self.mesh = self.frame.tet_mesh(object_mesh)
        twisted, _ = shapes.tet_state(self.mesh, None, self.frame.points(positions(bar, twist)),
                                      "the twist")
        self.states = [self.mesh.vertices.copy(), twisted]
        self.volumes = [tet_volume(self.mesh, s) for s in self.states]
        self.anchors = support.helpers.vertex_group_members(bar, "Bottom")
        self.volume_stiffness = bar.tetdeform.volume_stiffness  # the Solve panel's, as Morph's

    def solve(self, values, before=(), anchored=True):
        """Per value, the solved tet positions (solve frame), the sequence going through the
        samples `before` too; every sample flip-free."""
        distinct = np.unique(np.concatenate([values, before]))
        sequence = addon.morph_sequence(self.mesh, self.states, distinct,
                                        anchors=self.anchors if anchored else None,
                                        volume_stiffness=self.volume_stiffness)
        check(len(sequence.positions) == len(distinct)
              and all(s["inverted"] == 0 for s in sequence.stats),
              f"td.morph_sequence solved {len(distinct)} slider values, 0 inverted tets")
        return [sequence.positions[i] for i in np.searchsorted(distinct, values)]

    def object_points(self, tets):
        return self.frame.object_points(tets[:len(self.rest)])


def tet_volume(mesh, X):
    a, b, c, d = (X[mesh.tets[:, k]] for k in range(4))
    return float(np.einsum("ij,ij->i", b - a, np.cross(c - a, d - a)).sum() / 6)


def plays(bar, reference, values, expected, what):
    """Frame by frame: the evaluated mesh is the solve at the frame's value (a); the bound
    tets with the baked surface and the solved interior have none inverted (b); their volume
    is within 1% of the blend of the shapes' volumes (c); and nothing jumps from frame to
    frame."""
    length = np.ptp(reference.rest, axis=0).max()
    count = len(reference.rest)
    worst, worst_volume, min_det, pop = 0.0, 0.0, np.inf, 0.0
    # The top corners turn fastest: by the twist times their distance from the axis.
    speed = np.radians(TWIST_DEGREES) * np.linalg.norm(reference.rest[:, :2], axis=1).max()
    before = None
    for frame, value, tets in zip(FRAMES, values, expected):
        bpy.context.scene.frame_set(frame)
        shown = animation_io.evaluated_positions(bpy.context, bar)
        worst = max(worst, np.abs(shown - reference.object_points(tets)).max() / length)
        if before is not None and value > before[0]:
            pop = max(pop, np.abs(shown - before[1]).max() / (speed * (value - before[0])))
        before = value, shown
        baked = tets.copy()
        baked[:count] = reference.frame.points(shown)
        quality = addon.metrics(reference.mesh, baked)
        assert quality["inverted"] == 0, (frame, quality)
        min_det = min(min_det, quality["min_det"])
        blend = (1 - value) * reference.volumes[0] + value * reference.volumes[1]
        worst_volume = max(worst_volume, abs(tet_volume(reference.mesh, baked) / blend - 1))
    check(worst < TOLERANCE, f"{what}: at each frame the mesh is the morph solved at the "
                             f"slider's value (worst {worst:.2e} of the bar's length)")
    check(min_det > 0, f"{what}: 0 inverted tets on every frame (min det J {min_det:.3f})")
    check(worst_volume < 0.01, f"{what}: volume within {worst_volume:.3%} of the blend (< 1%)")
    if np.ptp(values) > 0:
        check(pop < 1.5, f"{what}: no frame jumps (the largest move between frames is "
                         f"{pop:.2f} times what turning the top corner by the slider's step "
                         "takes)")
    bpy.context.scene.frame_set(FRAMES[0])


def inbetweens_muted(bar):
    blocks = bar.data.shape_keys.key_blocks
    return [blocks[name].mute for name in animation_io.owned_keys(bar, NAME)]


def bake_to_keys(bar, reference, values, expected):
    print("morph bake: 12 frames to shape keys")
    settings = bar.tetdeform_morph_bake
    settings.output = 'KEYS'
    scene.activate(bar)
    started = time.perf_counter()
    bpy.ops.object.tetdeform_morph_bake()
    seconds = time.perf_counter() - started
    names = animation_io.owned_keys(bar, PREFIX)
    check(names == [f"{PREFIX} {f:04d}" for f in FRAMES], "one key per frame, in order")
    check(all(inbetweens_muted(bar)), "the morph's driven in-betweens are muted")
    check(settings.has_stats and settings.stat_frames == len(FRAMES)
          and settings.stat_inverted == 0 and settings.stat_min_det > 0,
          f"the panel's figures: {settings.stat_frames} frames, min det J "
          f"{settings.stat_min_det:.3f}, 0 inverted")
    print(f"  figures: {len(FRAMES)} frames in {seconds:.2f} s ({seconds / len(FRAMES):.3f} s a "
          f"frame; solving {settings.stat_solve_seconds:.2f} s, writing "
          f"{settings.stat_write_seconds:.2f} s, {settings.stat_iterations} Newton iterations; "
          f"{reference.mesh.num_tets} tets)")
    plays(bar, reference, values, expected, "keys")
    check(np.array_equal(positions(bar), reference.rest), "the mesh is unchanged")


def crossfade_shrinks(reference, values, shown):
    """What the bake fixes: between in-betweens the driven morph is a linear crossfade."""
    count = len(reference.rest)
    worst = 0.0
    for value, points, tets in zip(values, shown, reference.solve(values)):
        crossfaded = tets.copy()
        crossfaded[:count] = reference.frame.points(points)
        blend = (1 - value) * reference.volumes[0] + value * reference.volumes[1]
        worst = max(worst, 1 - tet_volume(reference.mesh, crossfaded) / blend)
    print(f"  the driven crossfade loses up to {worst:.2%} of the volume on these frames")


def rebake_replaces(bar, reference, values, expected):
    print("morph bake: baking again replaces the keys and their F-curves")
    keys = bar.data.shape_keys
    before = len(keys.key_blocks)
    bpy.ops.object.tetdeform_morph_bake()
    check(len(keys.key_blocks) == before, f"still {before} keys")
    paths = [c.data_path for c in scene.fcurves(keys)]
    check(len(paths) == len(set(paths)) == len(FRAMES), "one F-curve per frame key")
    plays(bar, reference, values, expected, "rebaked keys")


def bake_to_point_cache(bar, reference, values, expected):
    print("morph bake: to a PC2 point cache and a Mesh Cache modifier")
    settings = bar.tetdeform_morph_bake
    settings.output = 'POINT_CACHE'
    settings.cache_file = os.path.join(TMP, "morph.pc2")
    bpy.ops.object.tetdeform_morph_bake()
    check(not animation_io.owned_keys(bar, PREFIX), "the frame keys were replaced")
    modifier = bar.modifiers.get(PREFIX)
    check(modifier is not None and modifier.type == 'MESH_CACHE', "a Mesh Cache modifier")
    start, _rate, data = animation_io.read_pc2(settings.cache_file)
    check(start == FRAMES[0] and data.shape == (len(FRAMES), len(reference.rest), 3),
          f"the file holds {len(FRAMES)} frames from frame {start:g}")
    check(all(inbetweens_muted(bar)), "the in-betweens stay muted")
    plays(bar, reference, values, expected, "point cache")


class Labels:
    """A stand-in layout that keeps the labels a panel draws (test_ui checks the rest)."""

    def __init__(self):
        self.labels = []
        self.use_property_split = self.use_property_decorate = False

    def label(self, text="", **_kwargs):
        self.labels.append(text)

    def _any(self, *_args, **_kwargs):
        return self

    row = column = grid_flow = prop = operator = _any


def panel_labels():
    panel = type("Drawn", (), {"layout": Labels()})()
    morph_bake.VIEW3D_PT_tetdeform_morph_bake.draw(panel, bpy.context)
    return panel.layout.labels


def morph_again(bar):
    print("morph bake: Morph again while baked: its new in-betweens are on, the panel says so")
    check(not any("In-betweens on" in text for text in panel_labels()), "no warning while baked")
    bpy.ops.object.tetdeform_morph()
    check(not any(inbetweens_muted(bar)) and morph_bake.is_baked(bar, NAME),
          "the new in-betweens are on, the bake is still there")
    check(any("In-betweens on" in text for text in panel_labels()),
          "the Bake Morph panel warns that they add to the bake")


def cancelled(bar):
    print("morph bake: Esc (a cancelled job) changes nothing")
    bpy.context.scene.frame_set(4)
    before = state(bar)
    run = morph_bake.MorphBakeRun(bpy.context, bar)
    job = run.next_job()
    job.cancel()
    run.abort()
    check(state(bar) == before and bpy.context.scene.frame_current == 4,
          "keys, mutes, F-curves, modifiers and the mesh as they were; the frame too")
    bpy.context.scene.frame_set(FRAMES[0])


def clear_restores(bar, shown):
    print("morph bake: Clear Morph Bake removes the bake and gives the driven morph back")
    bpy.ops.object.tetdeform_morph_bake_clear()
    check(bar.modifiers.get(PREFIX) is None and not animation_io.owned_keys(bar, PREFIX),
          "no frame keys, no Mesh Cache modifier")
    check(not any(inbetweens_muted(bar)), "the in-betweens are on again")
    worst = max(np.abs(a - b).max() for a, b in zip(support.frames_shown(bar, FRAMES), shown))
    check(worst < 1e-6, f"every frame shows the driven morph again (worst {worst:.1e})")


def constant_slider(bar, reference):
    print("morph bake: an unanimated slider bakes its value on every frame")
    curves = scene.fcurves(bar)
    curves.remove(curves.find(f'["{NAME}"]'))
    bar[NAME] = 0.6
    bar.tetdeform_morph_bake.output = 'KEYS'
    bpy.ops.object.tetdeform_morph_bake()
    values = np.full(len(FRAMES), 0.6)
    # No step longer than the Morph's spacing (1 / (3 in-betweens + 1) = 0.25): from 0 on,
    # evenly through 0.2 and 0.4.
    stepped = reference.solve(values, before=[0.0, 0.2, 0.4])
    plays(bar, reference, values, stepped, "constant slider")
    direct = reference.solve(values[:1])[0]
    check(np.abs(direct - stepped[0]).max() < 1e-5, "anchored, solving 0.6 at once gives the "
                                                     "same shape")
    bpy.ops.object.tetdeform_morph_bake_clear()
    print("morph bake: unanchored, the same")
    bar.tetdeform_morph.anchor_group = ""
    bpy.ops.object.tetdeform_morph_bake()
    stepped = reference.solve(values, before=[0.0, 0.2, 0.4], anchored=False)
    plays(bar, reference, values, stepped, "unanchored")
    # Where an unanchored in-between sits (the gauge carried from sample to sample) depends on
    # the samples before it: solved at once, 0.6 differs by a rigid motion alone.
    direct = reference.solve(values[:1], anchored=False)[0]
    moved = np.abs(direct - stepped[0]).max()
    shape = np.abs(best_fit(direct, stepped[0]) - stepped[0]).max()
    # Predicted samples stop on the Newton decrement: positions to about 1e-5 of the diagonal.
    check(shape < 1e-4, f"solved at once, 0.6 differs by a rigid motion ({moved:.1e}; "
                        f"{shape:.1e} after a best fit)")
    bar.tetdeform_morph.anchor_group = "Bottom"
    bpy.ops.object.tetdeform_morph_bake_clear()


def best_fit(P, Q):
    """P moved rigidly onto Q (least squares, Kabsch)."""
    p, q = P - P.mean(axis=0), Q - Q.mean(axis=0)
    u, _s, vt = np.linalg.svd(p.T @ q)
    flip = np.diag([1.0, 1.0, np.sign(np.linalg.det(u @ vt))])
    return p @ (u @ flip @ vt) + Q.mean(axis=0)


def errors(bar):
    print("morph bake: errors change nothing")
    settings = bar.tetdeform_morph_bake
    before = state(bar)
    settings.use_scene_range = False
    settings.frame_start, settings.frame_end = 10, 5
    expect_error(bpy.ops.object.tetdeform_morph_bake, "empty")
    settings.use_scene_range = True
    settings.output, settings.cache_file = 'POINT_CACHE', ""
    expect_error(bpy.ops.object.tetdeform_morph_bake, "save the file")
    settings.output = 'KEYS'
    bar.tetdeform_morph.name = "Another Morph"
    expect_error(bpy.ops.object.tetdeform_morph_bake, "press morph first")
    bar.tetdeform_morph.name = NAME
    bpy.ops.object.tetdeform_unbind()
    expect_error(bpy.ops.object.tetdeform_morph_bake, "not bound")
    check(state(bar) == before, "nothing was written, muted or removed")


def not_morphed():
    print("morph bake: before Morph there is nothing to bake")
    bar, _twist = morphed_bar()
    before = state(bar)
    expect_error(bpy.ops.object.tetdeform_morph_bake, "no morph")
    check(state(bar) == before, "nothing changed")


def suzanne_in_a_cage():
    print("morph bake: Suzanne in a voxel cage; the ends are the shapes (the residual blended in)")
    scene.clear_scene()
    suzanne, _empty = scene.suzanne_scene()
    rest = positions(suzanne)
    twist = scene.simple_deform_key(suzanne, 'TWIST', 50, axis='Y')
    suzanne.tetdeform_morph.targets.add().shape_key = twist
    suzanne.tetdeform_morph.inbetweens = 3
    scene.activate(suzanne)
    bpy.ops.object.tetdeform_morph()
    for frame, value in ((1, 0.0), (4, 1.0)):
        suzanne[NAME] = value
        suzanne.keyframe_insert(f'["{NAME}"]', frame=frame)
    bpy.context.scene.frame_start, bpy.context.scene.frame_end = 1, 4
    suzanne.tetdeform_morph_bake.output = 'KEYS'
    bpy.ops.object.tetdeform_morph_bake()
    settings = suzanne.tetdeform_morph_bake
    check(settings.stat_frames == 4 and settings.stat_inverted == 0,
          f"4 frames baked, 0 inverted cage tets (min det J {settings.stat_min_det:.3f})")
    for frame, shape, what in ((1, rest, "the rest shape"), (4, positions(suzanne, twist),
                                                              "the To key")):
        bpy.context.scene.frame_set(frame)
        error = np.abs(animation_io.evaluated_positions(bpy.context, suzanne) - shape).max()
        check(error < 1e-5, f"frame {frame} is {what} ({error:.1e})")


def several_objects():
    print("morph bake: two morphed bars selected bake in one press, each as it would alone")
    bars = [morphed_bar()[0], morphed_bar(location=(3.0, 0.0, 0.0))[0]]
    alone = []
    for bar in bars:
        scene.activate(bar)
        bpy.ops.object.tetdeform_morph()
        key_slider(bar)
        bar.tetdeform_morph_bake.output = 'KEYS'
        bpy.ops.object.tetdeform_morph_bake()
        alone.append({name: positions(bar, name) for name in animation_io.owned_keys(bar, PREFIX)})
        bpy.ops.object.tetdeform_morph_bake_clear()
    scene.activate(bars[1])
    bars[0].select_set(True)
    bpy.ops.object.tetdeform_morph_bake()
    for bar, keys in zip(bars, alone):
        names = animation_io.owned_keys(bar, PREFIX)
        check(names == list(keys), f"'{bar.name}': the {len(keys)} frame keys baked alone")
        worst = max(np.abs(positions(bar, name) - keys[name]).max() for name in names)
        settings = bar.tetdeform_morph_bake
        check(worst <= 1e-6 and settings.stat_inverted == 0,
              f"'{bar.name}': each frame as baked alone (worst {worst:.1e}), 0 inverted tets "
              f"(min det J {settings.stat_min_det:.3f})")


not_morphed()
suzanne_in_a_cage()
several_objects()
bar, twist = morphed_bar()
bpy.ops.object.tetdeform_morph()
values = key_slider(bar)
reference = Reference(bar, twist)
expected = reference.solve(values)
shown = support.frames_shown(bar, FRAMES)
crossfade_shrinks(reference, values, shown)
bake_to_keys(bar, reference, values, expected)
rebake_replaces(bar, reference, values, expected)
bake_to_point_cache(bar, reference, values, expected)
cancelled(bar)
morph_again(bar)
clear_restores(bar, shown)
constant_slider(bar, reference)
errors(bar)
print("test_morph_bake: all passed")
