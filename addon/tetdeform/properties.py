# SPDX-License-Identifier: GPL-3.0-or-later
"""The settings stored on each object (Object.tetdeform): bind, anchors and handles, solver,
and the figures of the last solve. The tet mesh itself is an ID property, see helpers.py."""
import bpy
from bpy.props import (BoolProperty, CollectionProperty, EnumProperty, FloatProperty,
                       FloatVectorProperty, IntProperty, PointerProperty, StringProperty)
from bpy.types import PropertyGroup

from . import api, common, helpers, mesher

_IDENTITY = tuple(tuple(float(row == column) for column in range(4)) for row in range(4))
_ZERO = tuple(tuple(0.0 for _column in range(4)) for _row in range(4))


def _record_rest(handle):
    # Like the Hook modifier: the handle follows the control relative to where it is now.
    if handle.control is not None:
        try:
            helpers.record_rest(handle)
        except KeyError:  # a bone not typed in full yet: Solve names it
            pass


def _remove_if_unused(empty):
    """Removes the Empty Add Handle made when nothing refers to it (no handle, child,
    constraint or modifier; only the scenes and collections holding it) and it is not keyed."""
    users = bpy.data.user_map(subset=[empty])[empty]
    if empty.animation_data is None and all(
            isinstance(user, (bpy.types.Scene, bpy.types.Collection)) for user in users):
        bpy.data.objects.remove(empty)


def _control_changed(self, _context):
    _record_rest(self)
    common.note_bone(self)
    made = self.made_empty
    if made is not None and self.control not in (None, made):  # e.g. a bone chosen instead
        self.made_empty = None
        _remove_if_unused(made)


def _bone_changed(self, _context):
    # The same bone under its new name (picked again after a rename, or followed by
    # common.follow_bone) keeps the rest pose: recorded now, a posed bone would deform nothing.
    if not common.note_bone(self):
        _record_rest(self)


class TetDeformHandle(PropertyGroup):
    """A handle: the vertices of a group follow a control object's transform."""
    vertex_group: StringProperty(
        name="Vertex Group", update=common.group_update("vertex_group"),
        description="Vertices this handle moves; a vertex of weight w follows the fraction w of "
                    "the control's motion")
    vertex_group_identity: StringProperty(options={'HIDDEN'})  # common.IDENTITY
    control: PointerProperty(
        name="Control", type=bpy.types.Object, update=_control_changed,
        description="Object (usually an Empty) whose motion since bind moves the handle vertices")
    made_empty: PointerProperty(
        type=bpy.types.Object, options={'HIDDEN'},
        description="The Empty Add Handle made as the control, removed when another control "
                    "replaces it and nothing else uses it")
    bone: StringProperty(
        name="Bone", update=_bone_changed,
        description="With an armature as the control: the bone whose pose moves the handle")
    bone_identity: StringProperty(options={'HIDDEN'})
    bind_matrix: FloatVectorProperty(
        name="Bind Matrix", size=(4, 4), subtype='MATRIX', default=_IDENTITY,
        description="World matrix of the control (or its bone) when it was bound")
    bind_object_matrix: FloatVectorProperty(
        name="Bind Object Matrix", size=(4, 4), subtype='MATRIX', default=_ZERO,
        description="World matrix of the deformed object when the control was bound: the "
                    "handle follows the control's motion relative to the object")


class TetDeformSettings(PropertyGroup):
    # --- bind ---
    bind_mode: EnumProperty(
        name="Bind", default='TETRAHEDRALIZE',
        items=(('TETRAHEDRALIZE', "Mesh", "Fill the closed mesh itself with tets (TetGen)"),
               ('VOXEL_CAGE', "Voxel Cage", "Deform an automatic voxel cage around the mesh; "
                "works for open and non-manifold meshes"),
               ('CAGE_OBJECT', "Cage Object",
                "Deform your own closed low-poly cage around the mesh")))
    quality: FloatProperty(
        name="Quality", default=2.0, min=1.0, soft_max=4.0,
        description="Radius-edge ratio bound of the tets (lower: better shaped and more tets)")
    max_volume: FloatProperty(
        name="Max Volume", default=0.0, min=0.0, precision=4, step=0.1,
        description="Largest tet volume as a fraction of the bounding box (0: no bound)")
    cage_object: PointerProperty(
        name="Cage", type=bpy.types.Object, poll=lambda self, ob: ob.type == 'MESH',
        description="Closed mesh enclosing the object, deformed in its place")
    bind_time_limit: FloatProperty(
        name="Time Limit", default=mesher.DEFAULT_TIME_LIMIT, min=0.01, soft_min=1.0,
        unit='TIME_ABSOLUTE',
        description="Seconds TetGen may take to fill the mesh (or the cage object) with tets "
                    "before Bind stops it: a refinement that does not end stops there")
    cage_resolution: IntProperty(
        name="Resolution", default=32, min=2, soft_max=64,
        description="Voxels along the longest side of the object")
    smooth_surface: BoolProperty(
        name="Smooth Surface", default=True,
        description="Carry the object through the cage smoothly (Phong deformation), so that a "
                    "coarse cage bends it without creases along the cage's tets; off: "
                    "linearly in each cage tet, as Mesh Deform would (faceted where it bends)")

    # --- anchors and handles ---
    anchor_group: StringProperty(
        name="Anchors", update=common.group_update("anchor_group"),
        description="Vertex group of vertices that stay put (those of weight 0.5 and more)")
    anchor_group_identity: StringProperty(options={'HIDDEN'})  # common.IDENTITY
    handles: CollectionProperty(type=TetDeformHandle)
    active_handle: IntProperty(name="Active Handle", default=0)
    handle_shape_key: StringProperty(
        name="Shape Key Handles",
        description="Vertices moved in this shape key are handles kept where the key puts them")

    # --- scale region (Fig. 5: a part that prefers to grow or shrink) ---
    scale_group: StringProperty(
        name="Scale Region", update=common.group_update("scale_group"),
        description="Vertex group whose tets prefer to grow by Scale (weights blend from no "
                    "change at 0 to Scale at 1)")
    scale_group_identity: StringProperty(options={'HIDDEN'})
    scale_factors: FloatVectorProperty(
        name="Scale", size=3, default=(1.5, 1.5, 1.5), min=0.01, soft_max=4.0,
        description="Growth of the region along the three axes (1: unchanged)")
    scale_axes: EnumProperty(
        name="Axes", default='OBJECT',
        items=(('OBJECT', "Object", "The object's own axes"),
               ('CONTROL', "Empty", "The axes of an Empty (scale in any direction)")))
    scale_axes_object: PointerProperty(
        name="Axes Empty", type=bpy.types.Object,
        description="Object whose rotation gives the axes of Scale")

    # --- solve ---
    metric: EnumProperty(
        name="Metric", default='LSD',
        items=(('LSD', "LSD",
                "Least scaling distortion (Song & Liu): resists stretch, keeps volume"),
               ('IMR', "IMR", "Inverse mean ratio (Mesquite): the paper's comparison"),
               ('ARAP', "ARAP", "As-rigid-as-possible: ||J - R||^2")))
    # Animators expect a pulled limb to thin, not to swell: the paper's pure LSD (0) lets a bar
    # pulled 25% grow to 1.55 times its volume, 10 keeps it within 1% (README: the add-on's).
    volume_stiffness: FloatProperty(
        name="Volume Stiffness", default=api.DEFAULT_VOLUME_STIFFNESS, min=0.0, soft_max=32.0,
        step=100,
        description="Adds stiffness * (log det J)^2 per tet so that volume is kept under "
                    "stretching and squashing too (10, the default: a bar pulled 25% keeps its "
                    "volume within 1%; 0, the Pure LSD button: the paper's LSD alone, which lets a "
                    "stretched part widen, to 1.55 times its volume there). LSD and IMR; ARAP "
                    "ignores it")
    result_shape_key: StringProperty(
        name="Result Key", default="TetDeform",
        description="Shape key (relative to Basis) the result is written to; solving replaces it")
    use_heat_map: BoolProperty(
        name="Distortion Colors", default=False,
        description="Also write the per-vertex distortion as the color attribute "
                    "'TetDeform Distortion'")
    solver_mode: EnumProperty(
        name="Solver", default='newton',
        items=(('newton', "Projected Newton",
                "Newton with analytic positive semi-definite Hessians"),
               ('paper', "Paper", "The paper's inexact Newton (conjugate gradients)")))
    max_iterations: IntProperty(name="Max Iterations", default=200, min=1, soft_max=2000)
    gradient_tolerance: FloatProperty(
        name="Tolerance", default=1e-6, min=1e-12, max=1.0, precision=8, step=0.0001,
        description="Stop when the gradient falls below this fraction of its first value")
    time_limit: FloatProperty(name="Time Limit", default=0.0, min=0.0, unit='TIME_ABSOLUTE',
                              description="Stop after this many seconds (0: no limit)")

    # --- figures of the last solve, shown in the panel ---
    has_stats: BoolProperty(default=False)
    stat_status: StringProperty(name="Status")
    stat_iterations: IntProperty(name="Iterations")
    stat_seconds: FloatProperty(name="Time")
    stat_volume_ratio: FloatProperty(name="Volume Ratio", precision=5)
    stat_stretch: FloatProperty(name="Stretch", precision=5)
    stat_min_det: FloatProperty(name="Min det J", precision=5)
    stat_inverted: IntProperty(name="Inverted Tets")
    stat_handle_error: FloatProperty(name="Handle Error", precision=7)
    stat_warning: StringProperty(
        name="Warning", description="Why the last result looks far outside normal distortion")


_classes = (TetDeformHandle, TetDeformSettings)


def register():
    for cls in _classes:
        bpy.utils.register_class(cls)
    bpy.types.Object.tetdeform = PointerProperty(type=TetDeformSettings)


def unregister():
    del bpy.types.Object.tetdeform
    for cls in reversed(_classes):
        bpy.utils.unregister_class(cls)
