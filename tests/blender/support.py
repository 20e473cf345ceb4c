"""Shared by the blender -b tests: the repository, the add-on, the demo's scene builders, and
checks. Run as: blender -b --factory-startup --python-exit-code 1 --python test_x.py -- --repo R
with BLENDER_USER_SCRIPTS pointing at tests/blender/user_scripts (addons/tetdeform links to the
repository's add-on)."""
import argparse
import math
import os
import sys

import bpy
import numpy as np


def _repo():
    args = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    parser = argparse.ArgumentParser()
    parser.add_argument("--repo", default=os.path.join(os.path.dirname(__file__), "..", ".."))
    return os.path.abspath(parser.parse_known_args(args)[0].repo)


REPO = _repo()
sys.path.insert(0, os.path.join(REPO, "scripts"))
import demo_scene as scene  # noqa: E402  (found through the path set just above)

addon = scene.enable_addon()
if not os.path.realpath(addon.__file__).startswith(os.path.join(REPO, "addon", "tetdeform")):
    raise RuntimeError(f"tetdeform was loaded from {addon.__file__}, not from {REPO}/addon")
helpers, operators = addon.helpers, addon.operators
# The floor every workflow stands on (addon/tetdeform/{common,stored_bind,gathering,results}.py).
common, gathering, results = addon.common, addon.gathering, addon.results
stored_bind = addon.stored_bind


def expect_error(operator, fragment, **kwargs):
    """Runs an operator that must fail with a report containing fragment."""
    try:
        operator(**kwargs)
    except RuntimeError as error:
        if fragment.lower() not in str(error).lower():
            raise AssertionError(f"expected an error with {fragment!r}, got: {error}") from None
        print(f"  ok, reported: {str(error).strip()}")
        return
    raise AssertionError(f"expected an error with {fragment!r}, the operator succeeded")


def positions(obj, key_name=None):
    """Vertex positions of the mesh, or of one of its shape keys."""
    if key_name is None:
        return helpers.vertex_positions(obj.data)
    return helpers.shape_key_positions(obj.data.shape_keys.key_blocks[key_name])


def expected_handle_positions(obj, handle_index, rest):
    """Where the handle's vertices belong: its control's motion since bind, as for a Hook."""
    handle = obj.tetdeform.handles[handle_index]
    members = helpers.vertex_group_members(obj, handle.vertex_group)
    m = helpers.handle_transform(obj, handle)
    return members, rest[members] @ m[:3, :3].T + m[:3, 3]


def frames_shown(obj, frames):
    """obj's evaluated mesh (what shows: keys, drivers, modifiers) at each of the frames; the
    first frame is set again after."""
    out = []
    for frame in frames:
        bpy.context.scene.frame_set(frame)
        out.append(addon.animation_io.evaluated_positions(bpy.context, obj))
    bpy.context.scene.frame_set(frames[0])
    return out


def proportioned_copy(source, name, thickness):
    """A copy of the source's mesh (no keys, no modifiers) with its cross-section scaled: the
    same topology, beside it, its bottom in the group 'Bottom' and anchored; made active."""
    mesh = source.data.copy()
    obj = bpy.data.objects.new(name, mesh)
    bpy.context.collection.objects.link(obj)
    scene.activate(obj)
    if mesh.shape_keys is not None:
        obj.shape_key_clear()
    rest = positions(obj)
    rest[:, :2] *= thickness
    mesh.vertices.foreach_set("co", rest.ravel().astype(np.float32))
    mesh.update()
    obj.location.x = 3.0 * thickness
    scene.vertex_group(obj, "Bottom", lambda co: co.z < 1e-4)
    obj.tetdeform.anchor_group = "Bottom"
    return obj


def tip_turn(rest, points, members):
    """How far (degrees) the vertices `members` turn from rest to points (their best rigid fit)."""
    R = addon.api.rigid_fit(rest[members], points[members])[:3, :3]
    return math.degrees(math.acos(np.clip((np.trace(R) - 1) / 2, -1, 1)))


def delete_key_by_hand(obj, name):
    """Removes the shape key `name` as the minus button does. Blender 3.4 keeps the key's driver,
    pointing to nothing; a Blender that removes it along gets it back (a copy made before, moved
    out of the way meanwhile) pointing to the missing key, as a file saved by 3.4 holds it."""
    import bpy
    keys = obj.data.shape_keys
    drivers = keys.animation_data.drivers
    path = f'key_blocks["{bpy.utils.escape_identifier(name)}"].value'
    copy = drivers.from_existing(src_driver=drivers.find(path))
    copy.data_path = f'key_blocks["{bpy.utils.escape_identifier(keys.reference_key.name)}"].value'
    obj.shape_key_remove(keys.key_blocks[name])
    if drivers.find(path) is None:
        copy.data_path = path
    else:
        drivers.remove(copy)


def armature(name):
    """An armature with a bone Root (0,0,0)->(0,0,1) and its child Tip (0,0,4)->(0,0,5), its pose
    bones turned by Euler angles."""
    data = bpy.data.armatures.new(name)
    rig = bpy.data.objects.new(name, data)
    bpy.context.collection.objects.link(rig)
    scene.activate(rig)
    bpy.ops.object.mode_set(mode='EDIT')
    root = data.edit_bones.new("Root")
    root.head, root.tail = (0, 0, 0), (0, 0, 1)
    tip = data.edit_bones.new("Tip")
    tip.head, tip.tail = (0, 0, 4), (0, 0, 5)
    tip.parent = root
    bpy.ops.object.mode_set(mode='OBJECT')
    for bone in rig.pose.bones:
        bone.rotation_mode = 'XYZ'
    bpy.context.view_layer.update()
    return rig


def check(condition, message):
    if not condition:
        raise AssertionError(message)
    print(f"  ok, {message}")


def check_solved(obj, rest, volume_tolerance=None):
    """The result key exists relative to Basis, Basis and mesh are the rest shape, the stats
    are those of a flip-free deformation that reached its targets."""
    s = obj.tetdeform
    keys = obj.data.shape_keys.key_blocks
    check(s.result_shape_key in keys, f"shape key '{s.result_shape_key}' exists")
    check(keys[s.result_shape_key].relative_key == keys["Basis"], "it is relative to Basis")
    check(np.array_equal(positions(obj, "Basis"), rest), "Basis is unchanged")
    check(np.array_equal(positions(obj), rest), "the mesh data is unchanged")
    check(s.stat_status == "converged", f"status converged ({s.stat_status})")
    check(s.stat_inverted == 0, "0 inverted tets")
    check(s.stat_min_det > 0, f"min det J {s.stat_min_det:.4f} > 0")
    check(s.stat_handle_error < 1e-6, f"handle error {s.stat_handle_error:.2e}")
    if volume_tolerance is not None:
        check(abs(s.stat_volume_ratio - 1) < volume_tolerance,
              f"volume ratio {s.stat_volume_ratio:.5f} within {volume_tolerance:.0%}")


# --- the panels, drawn without a window ------------------------------------------------------

def _has_property(data, name):
    if name.startswith('["'):  # a custom property, shown by its data path
        try:
            data.path_resolve(name)
        except ValueError:
            return False
        return True
    return name in data.bl_rna.properties


class CheckingLayout:
    """Accepts the UILayout calls the panels make and fails on unknown names."""

    def __init__(self, shown):
        self.shown = shown
        self.use_property_split = self.use_property_decorate = self.alert = False

    def _child(self, *_args, **_kwargs):
        return self

    row = column = box = split = grid_flow = _child

    def label(self, text="", **_kwargs):
        self.shown.append(("label", text))

    def prop(self, data, name, **_kwargs):
        assert _has_property(data, name), f"no property {name!r} on {data}"
        self.shown.append(("prop", name))

    def prop_enum(self, data, name, value, **_kwargs):
        assert _has_property(data, name), f"no property {name!r} on {data}"
        assert value in data.bl_rna.properties[name].enum_items, f"no item {value!r} of {name!r}"
        self.shown.append(("prop_enum", f"{name}={value}"))

    def prop_search(self, data, name, search_data, search_name, **_kwargs):
        assert _has_property(data, name) and _has_property(search_data, search_name), name
        self.shown.append(("prop_search", name))

    def operator(self, idname, **_kwargs):
        module, name = idname.split(".")
        assert hasattr(getattr(bpy.ops, module), name), idname
        self.shown.append(("operator", idname))
        return type("OperatorProperties", (), {})()  # the panel may set the operator's options

    def template_list(self, list_type, _list_id, data, name, active_data, active_name, **_kwargs):
        assert hasattr(bpy.types, list_type), list_type
        assert _has_property(data, name) and _has_property(active_data, active_name)
        self.shown.append(("list", name))


def draw_all(context):
    """What the panels of the active object show: (kind, name or text) pairs."""
    shown = []
    for panel_class in (addon.ui._classes + addon.bake._classes + addon.morph._classes
                        + addon.learning._classes + addon.deformation_transfer._classes
                        + addon.live._classes + addon.morph_bake._classes):
        if not issubclass(panel_class, bpy.types.Panel) or not panel_class.poll(context):
            continue
        panel = type("Drawn", (), {"layout": CheckingLayout(shown)})()
        panel_class.draw(panel, context)
    return shown
