# SPDX-License-Identifier: GPL-3.0-or-later
"""What an object's Armature modifiers do to its vertices, as one affine map of object space per
vertex: Blender's linear blend skinning, or dual quaternion skinning under Preserve Volume, as
armature_deform computes them. A shape key goes through these modifiers, so a solved shape meant
to show after them is stored as a corrective: each vertex's map inverted, as the Corrective
Shape Keys workflow does (exact here, the maps being affine in the vertex)."""
import numpy as np
from mathutils import Matrix

# Below this total weight the Armature modifier leaves a vertex where it is (armature_deform).
_MIN_CONTRIBUTION = 1e-4
# Before an Armature modifier a shape key may only meet other armatures and a bake's Mesh
# Cache (which replaces the positions the armature then deforms, as a key does).
_BEFORE_ARMATURE = {'ARMATURE', 'MESH_CACHE'}


def _enabled(modifier):
    return modifier.show_viewport


def armature_modifiers(obj):
    """obj's enabled Armature modifiers that name an armature, in stack order, refused
    (ValueError saying what to change) where the result could not be made a corrective."""
    modifiers = [m for m in obj.modifiers if _enabled(m)]
    last = max((i for i, m in enumerate(modifiers) if m.type == 'ARMATURE' and m.object),
               default=-1)
    for modifier in modifiers[:last]:
        if modifier.type not in _BEFORE_ARMATURE:
            raise ValueError(
                f"the modifier '{modifier.name}' comes before the Armature modifier "
                f"'{modifiers[last].name}' of '{obj.name}': a shape key goes through it before "
                "the armature, so the result cannot be stored as a corrective. Move it below "
                "the Armature modifier, or apply it")
    armatures = [m for m in modifiers[:last + 1] if m.type == 'ARMATURE' and m.object]
    for modifier in armatures:
        if modifier.use_multi_modifier:
            raise ValueError(f"the Armature modifier '{modifier.name}' of '{obj.name}' has "
                             "Multi Modifier on: turn it off to solve through it")
        if modifier.use_bone_envelopes:
            raise ValueError(f"the Armature modifier '{modifier.name}' of '{obj.name}' deforms "
                             "by Bone Envelopes, which are not one map per vertex: turn Bone "
                             "Envelopes off (paint weights instead) to solve through it")
    return armatures


def deforms(obj, armature):
    """Whether the armature object deforms obj through one of its enabled Armature modifiers."""
    return any(m.type == 'ARMATURE' and m.object == armature and _enabled(m)
               for m in obj.modifiers)


class Weights:
    """obj's vertex-group weights as (vertex, group, weight) rows, in each vertex's own order
    (which dual quaternion blending depends on), and the groups' names; read once, as Blender
    gives no array access to them."""

    def __init__(self, obj):
        rows = [(v.index, g.group, g.weight) for v in obj.data.vertices for g in v.groups]
        rows = np.array(rows, dtype=np.float64).reshape(-1, 3)
        self.vertex = rows[:, 0].astype(np.int64)
        self.group = rows[:, 1].astype(np.int64)
        self.weight = rows[:, 2]
        self.count = len(obj.data.vertices)
        self.names = [g.name for g in obj.vertex_groups]
        # Each row's place among its vertex's rows: the round in which it is blended.
        first = np.searchsorted(self.vertex, self.vertex)
        self.place = np.arange(len(self.vertex)) - first

    def of_group(self, name):
        """(#V,) the weight of every vertex in the group `name` (0 outside it)."""
        weights = np.zeros(self.count)
        if name in self.names:
            rows = self.group == self.names.index(name)
            weights[self.vertex[rows]] = self.weight[rows]
        return weights


def _homogeneous(maps):
    full = np.zeros((len(maps), 4, 4))
    full[:, :3, :] = maps
    full[:, 3, 3] = 1.0
    return full


def _bone_rows(obj, modifier, weights):
    """(rows of weights that deform, the deforming bones' pose channels by group index)."""
    pose = modifier.object.pose
    bones = {}
    for index, name in enumerate(weights.names):
        channel = pose.bones.get(name)
        if channel is not None and channel.bone.use_deform:
            bones[index] = channel
    if not modifier.use_vertex_groups:
        return np.zeros(0, dtype=np.int64), bones
    rows = np.flatnonzero(np.isin(weights.group, list(bones)) & (weights.weight > 0))
    for index in np.unique(weights.group[rows]):
        if bones[index].bone.bbone_segments > 1:
            raise ValueError(f"the bone '{bones[index].name}' of '{modifier.object.name}' is a "
                             f"B-Bone ({bones[index].bone.bbone_segments} segments), which bends "
                             f"the vertices of '{obj.name}' by more than one map each: set its "
                             "Segments to 1 to solve through it")
    return rows, bones


def _channel_matrix(channel):
    """The pose channel's motion from rest in armature space (Blender's chan_mat)."""
    return np.array(channel.matrix @ channel.bone.matrix_local.inverted())


def _blend_linear(count, rows, weights, channels):
    """(#V, 3, 4) weighted means of the bones' maps and (#V,) total weights."""
    per_group = np.zeros((len(weights.names), 3, 4))
    for group, channel in channels.items():  # a matrix a bone, not a row
        per_group[group] = _channel_matrix(channel)[:3]
    total = np.zeros((count, 3, 4))
    np.add.at(total, weights.vertex[rows],
              weights.weight[rows, None, None] * per_group[weights.group[rows]])
    contribution = np.bincount(weights.vertex[rows], weights.weight[rows], minlength=count)
    return total / np.where(contribution > 0, contribution, 1.0)[:, None, None], contribution


def _dual_quaternion(channel):
    """(quaternion (4,), dual part (4,), scale 4x4 or None) of a bone, as mat4_to_dquat."""
    mat = Matrix(_channel_matrix(channel))
    base = channel.bone.matrix_local
    base_rs = mat @ base
    scale = np.array(base_rs.to_scale())
    scale_matrix = None
    rotation = mat
    if mat.determinant() < 0 or np.sum((scale - 1.0) ** 2) > 1e-8:
        # Scale split off in the bone's own frame, the rotation kept with the bone's Y axis
        # (orthogonalize_m4 about Y).
        orthogonal = base_rs.to_3x3()
        y = orthogonal.col[1].normalized()
        z = orthogonal.col[0].cross(y).normalized()
        x = y.cross(z)
        frame = Matrix((x, y, z)).transposed()
        base_r = frame.to_4x4()
        base_r.translation = base_rs.translation
        rotation = base_r @ base.inverted()
        scale_matrix = np.array(base @ (base_r.inverted() @ base_rs) @ base.inverted())
    q = np.array(rotation.to_quaternion())
    t = np.array(rotation.translation)
    dual = 0.5 * np.array([-(t[0] * q[1] + t[1] * q[2] + t[2] * q[3]),
                           t[0] * q[0] + t[1] * q[3] - t[2] * q[2],
                           -t[0] * q[3] + t[1] * q[0] + t[2] * q[1],
                           t[0] * q[2] - t[1] * q[1] + t[2] * q[0]])
    return q, dual, scale_matrix


def _blend_dual_quaternion(count, rows, weights, channels):
    """(#V, 3, 4) dual quaternion blends and (#V,) total weights: the bones blended in each
    vertex's order, each quaternion's sign chosen against the sum so far (add_weighted_dq_dq)."""
    groups = len(weights.names)
    bone_quaternion, bone_dual = np.zeros((groups, 4)), np.zeros((groups, 4))
    bone_scale, scaled = np.zeros((groups, 4, 4)), np.zeros(groups, dtype=bool)
    for group, channel in channels.items():  # one dual quaternion a bone, not a row
        bone_quaternion[group], bone_dual[group], scale = _dual_quaternion(channel)
        if scale is not None:
            bone_scale[group], scaled[group] = scale, True
    quaternions = np.zeros((count, 4))
    duals = np.zeros((count, 4))
    contribution = np.bincount(weights.vertex[rows], weights.weight[rows], minlength=count)
    for place in np.unique(weights.place[rows]):  # a vertex's k-th bones, all at once
        at = rows[weights.place[rows] == place]
        v, w, g = weights.vertex[at], weights.weight[at], weights.group[at]
        signed = np.where(np.einsum('ij,ij->i', quaternions[v], bone_quaternion[g]) < 0, -w, w)
        quaternions[v] += signed[:, None] * bone_quaternion[g]
        duals[v] += signed[:, None] * bone_dual[g]
    with_scale = rows[scaled[weights.group[rows]]]
    scales = np.zeros((count, 4, 4))
    np.add.at(scales, weights.vertex[with_scale],
              weights.weight[with_scale, None, None] * bone_scale[weights.group[with_scale]])
    scale_weight = np.bincount(weights.vertex[with_scale], weights.weight[with_scale],
                               minlength=count)
    safe = np.where(contribution > 0, contribution, 1.0)
    quaternions /= safe[:, None]
    duals /= safe[:, None]
    scales += (contribution - scale_weight)[:, None, None] * np.eye(4)
    scales /= safe[:, None, None]
    w, x, y, z = quaternions.T
    t0, t1, t2, t3 = duals.T
    rotation = np.stack([
        np.stack([w * w + x * x - y * y - z * z, 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), w * w + y * y - x * x - z * z, 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), w * w + z * z - x * x - y * y], -1),
    ], 1)
    translation = 2 * np.stack([-t0 * x + w * t1 - t2 * z + y * t3,
                                -t0 * y + t1 * z - x * t3 + w * t2,
                                -t0 * z + x * t2 + w * t3 - t1 * y], -1)
    length2 = np.einsum('ij,ij->i', quaternions, quaternions)
    inverse = np.where(length2 > 0, 1.0 / np.where(length2 > 0, length2, 1.0), 0.0)
    maps = np.zeros((count, 3, 4))
    maps[:, :, :3] = rotation
    maps[:, :, 3] = translation
    return inverse[:, None, None] * (_homogeneous(maps) @ scales)[:, :3], contribution


def _modifier_maps(obj, modifier, weights):
    """(#V, 3, 4) what one Armature modifier does to each vertex, in object space."""
    rows, channels = _bone_rows(obj, modifier, weights)
    blend = _blend_dual_quaternion if modifier.use_deform_preserve_volume else _blend_linear
    blended, contribution = blend(weights.count, rows, weights, channels)
    identity = np.eye(4)[:3]
    armature = np.where((contribution > _MIN_CONTRIBUTION)[:, None, None], blended, identity)
    if modifier.vertex_group and modifier.vertex_group in weights.names:
        mask = weights.of_group(modifier.vertex_group)
        if modifier.invert_vertex_group:
            mask = 1.0 - mask
        armature = identity + mask[:, None, None] * (armature - identity)
    # The modifier works in the armature's space: the mesh carried there and back.
    to_armature = np.array(modifier.object.matrix_world.inverted() @ obj.matrix_world)
    return (np.linalg.inv(to_armature) @ _homogeneous(armature) @ to_armature)[:, :3]


class Skin:
    """The affine maps (#V, 3, 4) of object space that obj's Armature modifiers apply to its
    vertices at the current pose (one modifier after the other)."""

    def __init__(self, maps):
        self.maps = maps

    def apply(self, points, vertices=None):
        """(n, 3) object-space points of the vertices (default: all) as the modifiers show
        them."""
        maps = self.maps if vertices is None else self.maps[vertices]
        return np.einsum('nij,nj->ni', maps[:, :, :3], points) + maps[:, :, 3]

    def invert(self, shown):
        """(#V, 3) the object-space positions the modifiers show as `shown`: a corrective."""
        return np.linalg.solve(self.maps[:, :, :3],
                               (np.asarray(shown, dtype=np.float64) - self.maps[:, :, 3])[..., None]
                               )[..., 0]


def skin(obj, read_weights=None):
    """The Skin of obj's Armature modifiers at the current pose, or None without any (refused
    as armature_modifiers refuses). read_weights: returns obj's Weights, called only when there
    are modifiers (a cache's; default: read them now)."""
    modifiers = armature_modifiers(obj)
    if not modifiers:
        return None
    weights = read_weights() if read_weights is not None else Weights(obj)
    maps = np.broadcast_to(np.eye(4), (weights.count, 4, 4)).copy()
    for modifier in modifiers:
        maps = _homogeneous(_modifier_maps(obj, modifier, weights)) @ maps
    det = np.linalg.det(maps[:, :3, :3])
    if not (np.abs(det) > 1e-12).all():
        vertex = int(np.argmin(np.abs(det)))
        raise ValueError(f"the Armature modifiers of '{obj.name}' flatten vertex {vertex} (a "
                         "bone scaled to zero?), so no shape key can show the result there: "
                         "give the bones a scale")
    return Skin(maps[:, :3])


def bone_motion(obj, armature, bone):
    """The 4x4 map of obj's space by which the armature's Armature modifier moves a vertex
    weighted to the bone alone, from the armature's rest pose. KeyError: no such bone."""
    channel = armature.pose.bones.get(bone)
    if channel is None:
        raise KeyError(bone)
    to_armature = np.array(armature.matrix_world.inverted() @ obj.matrix_world)
    return np.linalg.inv(to_armature) @ _channel_matrix(channel) @ to_armature
