"""Issue 26, items 10-14: what a character animator is told. A loose vertex and a duplicate face
are refused by Bind in the add-on's terms (the object named, Voxel Cage or Cage Object, and how
to delete them in Blender); a morph of a body with a thin flat hand is refused with advice that
works (a Voxel Cage, measured: Quality and Max Volume do not help); Add Handle's Empty does not
stay behind when a bone is chosen; the Overlap transfer warns only of tets reaching well outside
the source; the Volume Stiffness label fits the sidebar; Live, left by an Esc just after another
Esc cancelled a G, ends on the controls where they are."""
import math
import os
import sys

import bmesh
import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import support  # noqa: E402
from support import addon, check, helpers, positions, scene  # noqa: E402

bind = bpy.ops.object.tetdeform_bind


def refusal(operator):
    """The text of the error report the operator fails with."""
    try:
        operator()
    except RuntimeError as error:
        text = str(error).strip()
        return text[len("Error: "):] if text.startswith("Error: ") else text
    raise AssertionError("the operator succeeded")


def box(name, size=(1.0, 1.0, 1.0)):
    bpy.ops.mesh.primitive_cube_add(size=1.0)
    obj = bpy.context.active_object
    obj.name = name
    obj.scale = size
    bpy.ops.object.transform_apply(scale=True)
    return obj


def loose_vertex():
    print("messages 12: a loose vertex outside the surface is refused in the add-on's terms")
    scene.clear_scene()
    body = box("Body")
    bm = bmesh.new()
    bm.from_mesh(body.data)
    bm.verts.new((3.0, 0.0, 0.0))
    bm.to_mesh(body.data)
    bm.free()
    scene.activate(body)
    body.tetdeform.bind_mode = 'TETRAHEDRALIZE'
    message = refusal(bind)
    check(message == "'Body' cannot be filled with tets: vertices outside the closed surface: 1 "
                     "(delete loose vertices first). Delete them: in Edit Mode, Mesh > Clean Up "
                     "> Delete Loose; or bind it with a cage instead: set Bind to Voxel Cage or "
                     "Cage Object", f"refused: {message}")
    check("cage(V, F)" not in message and not helpers.is_bound(body), "no Python API advice, "
                                                                        "nothing bound")
    bpy.ops.object.mode_set(mode='EDIT')
    bpy.ops.mesh.select_all(action='SELECT')
    bpy.ops.mesh.delete_loose()
    bpy.ops.object.mode_set(mode='OBJECT')
    bind()
    check(helpers.is_bound(body), "after Mesh > Clean Up > Delete Loose, Bind works")


def duplicate_face():
    print("messages 14: a duplicate face is reported as one, with how to delete it")
    scene.clear_scene()
    cube = box("Body")
    verts = [v.co[:] for v in cube.data.vertices]
    faces = [tuple(p.vertices) for p in cube.data.polygons]
    mesh = bpy.data.meshes.new("Body")
    mesh.from_pydata(verts, [], faces + [faces[0]])  # a second face on face 0's vertices
    cube.data = mesh
    scene.activate(cube)
    cube.tetdeform.bind_mode = 'TETRAHEDRALIZE'
    message = refusal(bind)
    first = " ".join(str(i) for i in faces[0][:3])
    check(message == "'Body' cannot be filled with tets: 2 duplicate faces (on the same vertices "
                     f"as another face, first: vertices {first}; delete them). To delete them, "
                     "in Edit Mode: Select > Select All by Trait > Non Manifold, Delete > Only "
                     "Faces, then Select All by Trait > Non Manifold again and Face > Fill (Alt "
                     "F); or bind it with a cage instead: set Bind to Voxel Cage or Cage Object",
          f"refused: {message}")
    check("non-manifold edge" not in message and "self-intersecting" not in message,
          "not as non-manifold edges or self-intersecting faces")
    # Merge by Distance (what one would try first) leaves it: the advice is the one that works.
    bpy.ops.object.mode_set(mode='EDIT')
    bpy.ops.mesh.select_all(action='SELECT')
    bpy.ops.mesh.remove_doubles()
    bpy.ops.mesh.select_mode(type='EDGE')
    bpy.ops.mesh.select_all(action='DESELECT')
    bpy.ops.object.mode_set(mode='OBJECT')
    check(len(cube.data.polygons) == 7, "Merge by Distance leaves the 7th face")
    bpy.ops.object.mode_set(mode='EDIT')
    bpy.ops.mesh.select_non_manifold()
    bpy.ops.mesh.delete(type='ONLY_FACE')
    bpy.ops.mesh.select_non_manifold()
    bpy.ops.mesh.fill()
    bpy.ops.object.mode_set(mode='OBJECT')
    bind()
    check(helpers.is_bound(cube), f"the advice followed ({len(cube.data.polygons)} faces, "
                                  "triangles), Bind works")


def hand_body(thickness=0.04, segments=8):
    """The add-on's 1 x 1 x 3 bar (4 x 4 x 12 cells, triangulated) whose top is extruded into a
    flat hand: a 0.2 wrist narrowing it to `thickness`, then a 1 x thickness x 1 plate in
    `segments`."""
    bpy.ops.mesh.tetdeform_bar_add(cells=(4, 4, 12), size=(1.0, 1.0, 3.0))
    obj = bpy.context.active_object
    obj.name = "Body"
    bm = bmesh.new()
    bm.from_mesh(obj.data)
    top = [f for f in bm.faces if all(v.co.z > 3 - 1e-6 for v in f.verts)]
    for step in range(segments + 1):
        made = bmesh.ops.extrude_face_region(bm, geom=top)["geom"]
        for v in (e for e in made if isinstance(e, bmesh.types.BMVert)):
            if step == 0:
                v.co.z += 0.2
                v.co.y *= thickness
            else:
                v.co.z += 1.0 / segments
        bmesh.ops.delete(bm, geom=top, context='FACES')
        top = [f for f in made if isinstance(f, bmesh.types.BMFace)]
    bm.to_mesh(obj.data)
    bm.free()
    obj.data.update()
    return obj


def twist_key(obj, degrees, start=3.2):
    """A key turning the hand (above z = start) about the z axis, `degrees` per unit length."""
    rest = positions(obj)
    if obj.data.shape_keys is None:
        obj.shape_key_add(name="Basis", from_mix=False)
    key = obj.shape_key_add(name=f"Twist {degrees}", from_mix=False)
    a = math.radians(degrees) * np.clip(rest[:, 2] - start, 0.0, None)
    shape = rest.copy()
    shape[:, 0] = rest[:, 0] * np.cos(a) - rest[:, 1] * np.sin(a)
    shape[:, 1] = rest[:, 0] * np.sin(a) + rest[:, 1] * np.cos(a)
    key.data.foreach_set("co", shape.astype(np.float32).ravel())
    return key.name


def morph_to(obj, key):
    """Morph from Basis to the key alone (the targets list replaced)."""
    scene.activate(obj)
    obj.tetdeform_morph.targets.clear()
    obj.tetdeform_morph.targets.add().shape_key = key
    bpy.ops.object.tetdeform_morph()


def thin_hand():
    print("messages 13: a morph of a thin flat hand: the advice given is one that works")
    scene.clear_scene()
    body = hand_body()
    key = twist_key(body, 60.0)
    advice = ("Those tets have all four corners on the surface, across a part too thin for "
              "interior vertices (a flat hand, say): set Bind to Voxel Cage and press Bind (a "
              "lower Max Volume or Quality adds no vertex there). Press Bind again instead if the "
              "bind was made by a version before Bind added interior vertices. Nothing was "
              "changed")
    for quality, max_volume in ((2.0, 0.0), (1.1, 0.0), (2.0, 0.00005)):
        scene.bind(body, 'TETRAHEDRALIZE', quality=quality, max_volume=max_volume)
        message = refusal(lambda: morph_to(body, key))
        check(message.endswith(advice) and "all four vertices of each are on the surface" in
              message, f"Quality {quality}, Max Vol. {max_volume:g}: refused, "
                       f"'...{message[message.index('target: ') + 8:message.index(': all')]}'")
    check(body.data.shape_keys.key_blocks.keys() == ["Basis", key], "nothing was changed")
    scene.bind(body, 'VOXEL_CAGE')
    morph_to(body, key)
    settings = body.tetdeform_morph
    names = addon.animation_io.owned_keys(body, settings.name)
    last = np.abs(positions(body, names[-1]) - positions(body, key)).max()
    check(settings.stat_inverted == 0 and last < 1e-4,
          f"with a Voxel Cage the morph works: 0 inverted tets over {settings.stat_samples} "
          f"samples, the last in-between {last:.1e} from the key")


def transfer_reports(target):
    """The reports of Transfer on the target (the operator's finish, recorded)."""
    run_class = addon.deformation_transfer.TransferRun
    finish, reports = run_class.finish, []
    run_class.finish = lambda run: reports.extend(finish(run)) or reports
    try:
        scene.activate(target)
        bpy.ops.object.tetdeform_transfer()
    finally:
        run_class.finish = finish
    return [text for level, text in reports if level == 'WARNING']


def shell(source, name, width, height):
    """A bound bar around the source's lower part (both centred on the z axis)."""
    bpy.ops.mesh.tetdeform_bar_add(cells=(4, 4, 8), size=(width, width, height))
    obj = bpy.context.active_object
    obj.name = name
    scene.bind(obj, 'TETRAHEDRALIZE', quality=2.0, max_volume=0.002)
    obj.tetdeform_transfer.source = source
    obj.tetdeform_transfer.correspondence = 'OVERLAP'
    return obj


def overlap_warning():
    print("messages 14: Overlap warns only of a target reaching well outside the source")
    scene.clear_scene()
    bpy.ops.mesh.tetdeform_bar_add(cells=(4, 4, 16), size=(1.0, 1.0, 4.0))
    source = bpy.context.active_object
    source.name = "Body"
    scene.bind(source, 'TETRAHEDRALIZE', quality=2.0, max_volume=0.0005)
    scene.simple_deform_key(source, 'BEND', 60, axis='Y')
    size = np.linalg.norm(np.ptp(positions(source), axis=0))
    coat = shell(source, "Coat", 1.04, 2.0)  # 0.02 outside the body all round
    warnings = transfer_reports(coat)
    stats = coat.tetdeform_transfer
    check(stats.stat_unmatched > 0 and stats.stat_inverted == 0 and not warnings,
          f"a coat 0.02 outside ({0.02 / size:.2%} of the body's {size:.2f}): "
          f"{stats.stat_unmatched} of {stats.stat_tets} tets reach outside (in the panel), no "
          f"warning ({warnings})")
    sleeve = shell(source, "Sleeve", 2.0, 2.0)  # 0.5 outside, its corners 0.707
    warnings = transfer_reports(sleeve)
    stats = sleeve.tetdeform_transfer
    expected = (f"{stats.stat_unmatched} of {stats.stat_tets} target tets reach outside the "
                "source, up to 0.707 (17% of its size), and follow it by extrapolation there: "
                "check those parts, or place the target over the source")
    check(warnings == [expected], f"a sleeve 0.5 outside: warned '{warnings}'")


class LineLayout:
    """Records, for each property drawn, how many items share its line (a row's items do; a
    column's or a split's each have a line, or a column, of their own)."""

    def __init__(self, lines, line=None):
        self.lines, self.line = lines, line
        self.active = self.alert = True

    def row(self, **_kwargs):
        line = []
        self.lines.append(line)
        return LineLayout(self.lines, line)

    def column(self, **_kwargs):
        return LineLayout(self.lines)

    split = column

    def _item(self, name):
        if self.line is None:
            self.lines.append([name])
        else:
            self.line.append(name)

    def prop(self, _data, name, **_kwargs):
        self._item(name)

    def operator(self, idname, **_kwargs):
        self._item(idname)
        return type("OperatorProperties", (), {})()

    def label(self, text="", **_kwargs):
        self._item(text)


def volume_stiffness_label():
    print("messages 14: Volume Stiffness has the sidebar's width to itself")
    scene.clear_scene()
    bar, _empty = scene.bar_scene(degrees=0.0)
    scene.activate(bar)
    lines = []
    panel = type("Drawn", (), {"layout": LineLayout(lines)})()
    addon.ui.VIEW3D_PT_tetdeform_solve.draw(panel, bpy.context)
    line = next(line for line in lines if "volume_stiffness" in line)
    # Beside the Pure LSD button the label showed as "Volum 10" at the default sidebar width
    # (229 pixels, a screenshot of the real window under Xvfb); alone, "Volume Stiffness 10".
    check(line == ["volume_stiffness"], f"its line holds {line} (the Pure LSD button below)")


def handle_empty():
    print("messages 14: the Empty Add Handle made does not stay behind when a bone is chosen")
    scene.clear_scene()
    bar, empty = scene.bar_scene(degrees=0.0)
    handle = bar.tetdeform.handles[0]
    made = empty.name
    bpy.ops.object.armature_add(location=(0.0, 0.0, 6.0))  # its bone "Bone" up to z = 7
    rig = bpy.context.active_object
    handle.control, handle.bone = rig, "Bone"
    check(made not in bpy.data.objects, f"'{made}' was removed when the armature was chosen")
    rig.pose.bones["Bone"].location = (0.0, 0.0, 0.3)  # along its local z: world -y
    bpy.context.view_layer.update()
    rest = positions(bar)
    scene.solve(bar)
    members, expected = support.expected_handle_positions(bar, 0, rest)
    error = np.abs(positions(bar, "TetDeform")[members] - expected).max()
    moved = np.abs(expected - rest[members]).max()
    check(moved > 0.1 and error < 1e-6 and bar.tetdeform.stat_inverted == 0,
          f"the bone moves the handle by {moved:.2f} ({error:.1e} off, 0 inverted tets)")
    print("  an Empty that is keyed (or parents, or is a constraint's target) stays")
    scene.activate(bar)
    bar.vertex_groups.active_index = bar.vertex_groups["Top"].index
    bpy.ops.object.tetdeform_handle_add(create_empty=True)
    keyed = bar.tetdeform.handles[-1].control
    keyed.keyframe_insert("location", frame=1)
    bar.tetdeform.handles[-1].control = rig
    check(keyed.name in bpy.data.objects, f"the keyed '{keyed.name}' was kept")


def live_leaves_where_the_controls_are():
    print("messages 10: Esc cancelling a G, then Esc leaving Live before a tick saw it")
    scene.clear_scene()
    bar, empty = scene.bar_scene(degrees=0.0)
    rest = positions(bar)
    session = addon.live.LiveSession(bar)
    start = empty.matrix_world.copy()
    empty.matrix_world = scene.bar_bend_matrix(bar, 45.0)  # the G drag, seen by the ticks
    bpy.context.view_layer.update()
    for _ in range(200):
        if session.update(0.025)["done"]:
            break
    empty.matrix_world = start  # Esc cancels the G: no tick before Live is left
    bpy.context.view_layer.update()
    session.finish()
    members, expected = support.expected_handle_positions(bar, 0, rest)
    gap = np.abs(positions(bar, "TetDeform")[members] - expected).max()
    check(gap < 1e-4 and bar.tetdeform.stat_inverted == 0,
          f"Live ends on the Empty where Esc put it back ({gap:.1e}; it ended on the dragged "
          "pose, 2.4 away, before), 0 inverted tets")


def main():
    live_leaves_where_the_controls_are()
    loose_vertex()
    duplicate_face()
    thin_hand()
    overlap_warning()
    volume_stiffness_label()
    handle_empty()
    print("test_character_messages: all passed")


main()
