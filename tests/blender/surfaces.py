"""Issue 27's scenes as Blender objects, for the blender -b suites and scripts/render_surfaces.py
and bench_surfaces.py: the arm (tests/python/surface_figures.py) smooth-shaded, its lower 30% the
"Anchors" group, its upper 30% a handle whose Empty bends it 90 degrees at the middle and twists
it 90; a dense UV sphere with its cap turned; Suzanne subdivided with an ear turned up; and the
figures measured on what Blender shows (the evaluated mesh)."""
import collections
import os
import sys

import bpy
import numpy as np
from mathutils import Matrix

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "python"))
import surface_figures  # noqa: E402


def mesh_object(name, V, F):
    """A smooth-shaded mesh object of V (#V, 3), F (#F, 3) at the origin."""
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata(V.tolist(), [], F.tolist())
    mesh.polygons.foreach_set("use_smooth", [True] * len(mesh.polygons))
    mesh.update()
    obj = bpy.data.objects.new(name, mesh)
    bpy.context.scene.collection.objects.link(obj)
    return obj


def group(obj, name, members):
    obj.vertex_groups.new(name=name).add([int(i) for i in members], 1.0, 'REPLACE')


# A scene's object, its handle's Empty, anchor and handle vertex indices, and the 4x4 transform
# the Empty moves the handle by.
Scene = collections.namedtuple("Scene", "obj empty anchors handle transform")


def handle_scene(scene, obj, anchors, handle, transform, mode='VOXEL_CAGE', **bind_settings):
    """The Scene of obj bound with `mode` at the add-on's defaults (plus bind_settings),
    `anchors` its Anchors group and `handle` its Hand group, whose Empty moves it by the 4x4
    `transform` (object space, the object at the origin)."""
    group(obj, "Anchors", anchors)
    group(obj, "Hand", handle)
    scene.bind(obj, mode, **bind_settings)
    obj.tetdeform.anchor_group = "Anchors"
    empty = scene.add_handle(obj, "Hand")
    empty.matrix_world = Matrix(np.asarray(transform).tolist()) @ empty.matrix_world
    return Scene(obj, empty, anchors, handle, np.asarray(transform))


def arm_scene(scene, mode='VOXEL_CAGE', bend=90.0, twist=90.0, **bind_settings):
    """The Scene of the arm bent by surface_figures.arm_bend."""
    V, F = surface_figures.arm()
    anchors, handle = surface_figures.arm_constraints(V)
    return handle_scene(scene, mesh_object("Arm", V, F), anchors, handle,
                        surface_figures.arm_bend(bend, twist), mode, **bind_settings)


def rotation_about(axis, degrees, pivot):
    """4x4 rotation by `degrees` about `axis` (0, 1, 2) through the point pivot."""
    M = np.array(Matrix.Rotation(np.radians(degrees), 4, "XYZ"[axis]))
    M[:3, 3] = np.asarray(pivot) - M[:3, :3] @ np.asarray(pivot)
    return M


def sphere_scene(scene, **bind_settings):
    """A 50.9k-vertex UV sphere (radius 1, 320 x 160), its top cap (z > 0.5) turned 45 degrees
    about the x axis, its bottom (z < -0.5) anchored: its Scene."""
    bpy.ops.mesh.primitive_uv_sphere_add(segments=320, ring_count=160, radius=1.0)
    obj = bpy.context.active_object
    obj.data.polygons.foreach_set("use_smooth", [True] * len(obj.data.polygons))
    V = np.array([v.co[:] for v in obj.data.vertices])
    anchors, handle = np.flatnonzero(V[:, 2] < -0.5), np.flatnonzero(V[:, 2] > 0.5)
    return handle_scene(scene, obj, anchors, handle, rotation_about(0, 45.0, (0, 0, 0)),
                        **bind_settings)


def suzanne_scene(scene, **bind_settings):
    """Suzanne subdivided three times (Catmull-Clark, applied), her left ear (x > 1) turned
    up 30 degrees about the y axis through (0.8, 0, 0.3), her middle (|x| < 0.5) anchored:
    her Scene."""
    bpy.ops.mesh.primitive_monkey_add()
    obj = bpy.context.active_object
    subdivision = obj.modifiers.new("Subdivision", 'SUBSURF')
    subdivision.levels = 3
    bpy.ops.object.modifier_apply(modifier=subdivision.name)
    obj.data.polygons.foreach_set("use_smooth", [True] * len(obj.data.polygons))
    V = np.array([v.co[:] for v in obj.data.vertices])
    anchors, handle = np.flatnonzero(np.abs(V[:, 0]) < 0.5), np.flatnonzero(V[:, 0] > 1.0)
    return handle_scene(scene, obj, anchors, handle, rotation_about(1, -30.0, (0.8, 0.0, 0.3)),
                        **bind_settings)


def shown(obj):
    """(#V, 3) positions of obj as Blender shows it (after the modifier stack)."""
    depsgraph = bpy.context.evaluated_depsgraph_get()
    mesh = obj.evaluated_get(depsgraph).data
    co = np.empty(3 * len(mesh.vertices))
    mesh.vertices.foreach_get("co", co)
    return co.reshape(-1, 3)


def triangles(obj):
    """(#T, 3) the mesh's faces as Blender triangulates them for display."""
    obj.data.calc_loop_triangles()
    return np.array([t.vertices[:] for t in obj.data.loop_triangles])


def figures(obj, rest, anchors, handle):
    """{'crease', 'across', 'inside', 'dent'} of what obj shows now (crease figures only for a
    cage bind: the cage tets come from its stored embedding)."""
    import tetdeform
    F = triangles(obj)
    constrained = np.concatenate([anchors, handle])
    now = shown(obj)
    out = {"dent": surface_figures.dent_figure(rest, now, F, constrained)}
    _kind, _mesh, embedding, _count = tetdeform.helpers.load_bind(obj)
    if embedding is not None:
        out["crease"], out["across"], out["inside"] = surface_figures.crease_figure(
            rest, now, F, constrained, embedding.tet, np.unique(embedding.tet[constrained]))
    return out


def moved(rest, members, transform):
    """(#members, 3): rest[members] moved by the 4x4 transform."""
    return (np.c_[rest[members], np.ones(len(members))] @ np.asarray(transform).T)[:, :3]
