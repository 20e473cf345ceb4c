# SPDX-License-Identifier: GPL-3.0-or-later
"""Moving data between Blender and numpy: mesh arrays, vertex groups, shape keys, colors, and the
bind stored with the object."""
import zlib

import numpy as np
from mathutils import Matrix, Quaternion, Vector

from . import api, skinning

# The bind lives in an ID property on the object, so it is saved in the .blend file and goes
# with the object when it is copied or appended. The leading underscore keeps it out of the
# Custom Properties panel.
BIND_KEY = "_tetdeform_bind"
HEAT_MAP_ATTRIBUTE = "TetDeform Distortion"


def is_mesh_object(obj):
    """True for a mesh object: what every TetDeform panel and operator works on."""
    return obj is not None and obj.type == 'MESH'


def vertex_positions(mesh):
    """(#V, 3) float64 rest positions (object space)."""
    co = np.empty(len(mesh.vertices) * 3, dtype=np.float64)
    mesh.vertices.foreach_get("co", co)
    return co.reshape(-1, 3)


def triangles(mesh):
    """(#F, 3) int32 triangulation of the faces."""
    mesh.calc_loop_triangles()
    tris = np.empty(len(mesh.loop_triangles) * 3, dtype=np.int32)
    mesh.loop_triangles.foreach_get("vertices", tris)
    return tris.reshape(-1, 3)


def object_surface(obj):
    """Vertices and triangles of a mesh object in its own object space."""
    return vertex_positions(obj.data), triangles(obj.data)


def surface_in_space_of(obj, other):
    """The surface of mesh object `other` in the object space of `obj`."""
    V, F = object_surface(other)
    m = np.array(obj.matrix_world.inverted() @ other.matrix_world)
    return V @ m[:3, :3].T + m[:3, 3], F


def vertex_group_weights(obj, name):
    """(indices int32, weights float64) of the vertices with a non-zero weight in group `name`."""
    index = obj.vertex_groups[name].index
    members, weights = [], []
    for v in obj.data.vertices:
        for g in v.groups:
            if g.group == index and g.weight > 0.0:
                members.append(v.index)
                weights.append(g.weight)
    return np.array(members, dtype=np.int32), np.array(weights, dtype=np.float64)


def vertex_group_members(obj, name):
    """Indices (int32) of the vertices with a non-zero weight in group `name`."""
    return vertex_group_weights(obj, name)[0]


def first_non_finite(points):
    """Index of the first row of points (n, 3) with a NaN or infinite value, or None."""
    bad = ~np.isfinite(points).all(axis=1)
    return int(np.argmax(bad)) if bad.any() else None


def fingerprint(points, dtype=np.float64):
    """A checksum of exact positions: tells cheaply (panel redraws) whether any vertex moved.
    dtype: what they are exact in (float32 for a shape key's, half the bytes to read)."""
    # A string: ID properties hold signed 32-bit integers only.
    return f"{zlib.crc32(np.ascontiguousarray(points, dtype=dtype).tobytes()):08x}"


def shape_key_positions(key_block):
    co = np.empty(len(key_block.data) * 3, dtype=np.float64)
    key_block.data.foreach_get("co", co)
    return co.reshape(-1, 3)


def write_shape_key(obj, name, positions):
    """Writes positions into shape key `name` relative to Basis (made if missing), replacing the
    key's previous content; the mesh data itself is left alone."""
    if obj.data.shape_keys is None:
        obj.shape_key_add(name="Basis", from_mix=False)
    basis = obj.data.shape_keys.reference_key
    key = obj.data.shape_keys.key_blocks.get(name) or obj.shape_key_add(name=name, from_mix=False)
    key.relative_key = basis
    key.data.foreach_set("co", np.ascontiguousarray(positions, dtype=np.float32).ravel())
    key.value = 1.0
    obj.data.update()
    return key


def write_heat_map(mesh, distortion):
    """Per-vertex colors from distortion: 0 blue, green, red from the 99th percentile on (a few
    extreme vertices would otherwise leave everything else blue)."""
    top = float(np.percentile(distortion, 99)) if len(distortion) else 0.0
    t = np.clip(distortion / top, 0, 1) if top > 0 else np.zeros_like(distortion)
    rgba = np.stack([np.clip(2 * t - 1, 0, 1), 1 - np.abs(2 * t - 1), np.clip(1 - 2 * t, 0, 1),
                     np.ones_like(t)], axis=1)
    attribute = mesh.color_attributes.get(HEAT_MAP_ATTRIBUTE)
    if attribute is None:
        attribute = mesh.color_attributes.new(HEAT_MAP_ATTRIBUTE, 'FLOAT_COLOR', 'POINT')
    attribute.data.foreach_set("color", rgba.astype(np.float32).ravel())
    mesh.update()


def _flat(a, dtype):
    # ID properties take a flat int32 or float64 buffer as it is: ten times faster than a list
    # (1.1 s for a 1.1M-tet bind as lists, on Blender's main thread).
    return np.ascontiguousarray(a, dtype=dtype).ravel()


def store_bind(obj, kind, tet_mesh, embedding=None):
    """Saves the tet mesh (object space; and the object's embedding in a cage) on the object."""
    bind = {"kind": kind,
            "vertex_count": len(obj.data.vertices),
            "fingerprint": fingerprint(vertex_positions(obj.data)),
            "vertices": _flat(tet_mesh.vertices, np.float64),
            "tets": _flat(tet_mesh.tets, np.int32),
            "num_surface_vertices": tet_mesh.num_surface_vertices}
    if embedding is not None:
        bind.update({"embed_tet": _flat(embedding.tet, np.int32),
                     "embed_bary": _flat(embedding.bary, np.float64),
                     "embed_vertices": _flat(embedding.vertices, np.int32),
                     "embed_outside": embedding.outside})
    obj[BIND_KEY] = bind


def _array(prop, dtype, columns=None):
    a = np.asarray(memoryview(prop)).astype(dtype, copy=False)  # ID arrays expose a buffer
    return a.reshape(-1, columns) if columns else a


def load_bind(obj):
    """(kind, TetMesh, Embedding or None, vertex count at bind), or None when not bound."""
    bind = obj.get(BIND_KEY)
    if bind is None:
        return None
    mesh = api.TetMesh(_array(bind["vertices"], np.float64, 3), _array(bind["tets"], np.int32, 4),
                       bind["num_surface_vertices"])
    embedding = None
    if "embed_tet" in bind:
        embedding = api.Embedding.from_arrays(
            mesh, _array(bind["embed_tet"], np.int32), _array(bind["embed_bary"], np.float64, 4),
            _array(bind["embed_vertices"], np.int32, 4), bind["embed_outside"],
            smoothness=api.DEFAULT_SMOOTHNESS if obj.tetdeform.smooth_surface else 0.0)
    return bind["kind"], mesh, embedding, bind["vertex_count"]


def is_bound(obj):
    return BIND_KEY in obj


def bind_summary(obj):
    """(kind, #tets, vertex count at bind) of the stored bind, without rebuilding it."""
    bind = obj[BIND_KEY]
    return bind["kind"], len(bind["tets"]) // 4, bind["vertex_count"]


def bind_fingerprint(obj):
    """fingerprint() of the rest positions when the object was bound (None for older binds)."""
    return obj[BIND_KEY].get("fingerprint")


def remove_bind(obj):
    del obj[BIND_KEY]


def control_matrix(handle):
    """World matrix (mathutils 4x4) of the handle's control: the control object's, or with an
    armature and a bone named, that bone's pose (as the Child Of constraint reads it). Raises
    KeyError when the bone does not exist."""
    control = handle.control
    if handle.bone and control.type == 'ARMATURE':
        bone = control.pose.bones.get(handle.bone)
        if bone is None:
            raise KeyError(handle.bone)
        return control.matrix_world @ bone.matrix
    return control.matrix_world.copy()


def record_rest(handle):
    """Makes the control's current pose, relative to the handle's object, the handle's rest."""
    handle.bind_matrix = control_matrix(handle)
    handle.bind_object_matrix = handle.id_data.matrix_world


def _bind_object_matrix(obj, handle):
    m = Matrix(handle.bind_object_matrix)
    # A zero matrix: a handle recorded before the object's matrix was kept with it. Those were
    # solved relative to wherever the object is now, which this keeps.
    return obj.matrix_world if m.determinant() == 0 else m


def handle_transform(obj, handle):
    """The control's motion since bind relative to obj, as a 4x4 transform (numpy) of obj's
    local space: O_now^-1 C_now C_bind^-1 O_bind, with C the control's and O the object's world
    matrices. A control that moves along with the object (parented to it, or both moved by their
    rig) moves no handle, as for a Hook. A bone of an armature that deforms obj through an
    Armature modifier moves it as that modifier moves the vertices weighted to the bone alone,
    from the armature's rest pose (the pose obj's rest shape is in), whatever pose it was picked
    in."""
    control = handle.control
    if handle.bone and control.type == 'ARMATURE' and skinning.deforms(obj, control):
        return skinning.bone_motion(obj, control, handle.bone)
    motion = control_matrix(handle) @ handle.bind_matrix.inverted()
    return np.array(obj.matrix_world.inverted() @ motion @ _bind_object_matrix(obj, handle))


def partial_transform(transform, weight, pivot):
    """The affine 4x4 transform applied by the fraction weight in [0, 1]: its rotation about
    pivot (3,) by slerp, its scale and the pivot's motion linearly. Unlike a linear blend of
    positions (the Hook modifier's falloff) a half-weighted vertex turns half as far instead of
    cutting the corner."""
    to_pivot = Matrix.Translation(Vector(pivot))
    moved, turned, scaled = (to_pivot.inverted() @ Matrix(transform) @ to_pivot).decompose()
    part = Matrix.LocRotScale(moved * weight, Quaternion().slerp(turned, weight),
                              Vector((1.0, 1.0, 1.0)).lerp(scaled, weight))
    return np.array(to_pivot @ part @ to_pivot.inverted())


class SolveFrame:
    """The space the solver works in: object space times the linear part L (3x3) of the object's
    world matrix, so that distortion is measured in world lengths and angles whatever the
    object's unapplied scale, rotation or mirroring (the translation is left out: it changes
    nothing and keeps coordinates small)."""

    def __init__(self, obj):
        self.linear = np.array(obj.matrix_world)[:3, :3]
        if not np.isfinite(self.linear).all():
            raise ValueError(f"the transform of '{obj.name}' is not finite")
        scale = np.abs(np.linalg.det(self.linear)) ** (1.0 / 3.0)
        if not scale > 0 or np.linalg.cond(self.linear) > 1e8:
            raise ValueError(f"'{obj.name}' has a zero scale on some axis (Scale "
                             f"{tuple(round(s, 4) for s in obj.scale)}): give every axis a scale")
        self._homogeneous = np.eye(4)
        self._homogeneous[:3, :3] = self.linear

    def points(self, object_points):
        """(n, 3) object-space points in the solve frame."""
        return np.asarray(object_points) @ self.linear.T

    def object_points(self, frame_points):
        """(n, 3) solve-frame points back in object space."""
        return np.linalg.solve(self.linear, np.asarray(frame_points).T).T

    def transform(self, object_transform):
        """A 4x4 transform of object space as a transform of the solve frame."""
        return self._homogeneous @ object_transform @ np.linalg.inv(self._homogeneous)

    def from_frame(self, other, frame_points, frame_transforms):
        """Points (n, 3) and 4x4 transforms (None kept) of another solve frame of the same
        object (an earlier frame of a bake whose object turned or scaled since) in this one."""
        if np.array_equal(self.linear, other.linear):
            return frame_points, frame_transforms
        to_object = np.linalg.inv(other._homogeneous)
        return (self.points(other.object_points(frame_points)),
                [None if t is None else self.transform(to_object @ t @ other._homogeneous)
                 for t in frame_transforms])

    def tet_mesh(self, object_mesh):
        """The object-space TetMesh in the solve frame (a mirroring frame reorders the tets'
        vertices to keep them positively oriented; the indices stay)."""
        return api.TetMesh(self.points(object_mesh.vertices), object_mesh.tets,
                           object_mesh.num_surface_vertices)
