"""A character-like limb built in code for the blender -b suites: a closed tube "arm" with an
Armature modifier (automatic weights from an Upper and a Lower bone), its shoulder end a vertex
group for the anchors and its hand end a group for a handle driven by the Lower bone."""
import math

import bpy

from support import addon, positions

LENGTH, RADIUS = 4.0, 0.3


def tube(name, around=16, rings=33, radius=RADIUS, length=LENGTH):
    """A closed tube along +Z from the origin: rings of `around` vertices, capped."""
    verts, faces = [], []
    for ring in range(rings):
        z = length * ring / (rings - 1)
        for a in range(around):
            t = 2 * math.pi * a / around
            verts.append((radius * math.cos(t), radius * math.sin(t), z))
    for ring in range(rings - 1):
        for a in range(around):
            b = (a + 1) % around
            faces.append((ring * around + a, ring * around + b, (ring + 1) * around + b,
                          (ring + 1) * around + a))
    faces.append(tuple(range(around))[::-1])
    faces.append(tuple((rings - 1) * around + a for a in range(around)))
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata(verts, [], faces)
    mesh.update()
    obj = bpy.data.objects.new(name, mesh)
    bpy.context.scene.collection.objects.link(obj)
    return obj


def rig(name="Rig", location=(0.0, 0.0, 0.0)):
    """An armature of two connected bones along +Z: Upper (0..2) and Lower (2..4)."""
    data = bpy.data.armatures.new(name)
    armature = bpy.data.objects.new(name, data)
    bpy.context.scene.collection.objects.link(armature)
    armature.location = location
    bpy.context.view_layer.objects.active = armature
    bpy.ops.object.mode_set(mode='EDIT')
    upper = data.edit_bones.new("Upper")
    upper.head, upper.tail = (0, 0, 0), (0, 0, LENGTH / 2)
    lower = data.edit_bones.new("Lower")
    lower.head, lower.tail = (0, 0, LENGTH / 2), (0, 0, LENGTH)
    lower.parent, lower.use_connect = upper, True
    bpy.ops.object.mode_set(mode='OBJECT')
    for channel in armature.pose.bones:
        channel.rotation_mode = 'XYZ'
    return armature


def skin_automatic(body, armature):
    """Ctrl+P > With Automatic Weights: an Armature modifier and bone heat weights."""
    bpy.ops.object.select_all(action='DESELECT')
    body.select_set(True)
    armature.select_set(True)
    bpy.context.view_layer.objects.active = armature
    bpy.ops.object.parent_set(type='ARMATURE_AUTO')
    return body.modifiers[-1]


def skin_painted(body, armature, blend=0.8):
    """An Armature modifier and weights painted by hand, as it were: Upper below the elbow,
    Lower above it, blended linearly over `blend` around it (z = LENGTH / 2)."""
    body.parent = armature
    modifier = body.modifiers.new("Armature", 'ARMATURE')
    modifier.object = armature
    upper, lower = body.vertex_groups.new(name="Upper"), body.vertex_groups.new(name="Lower")
    for v in body.data.vertices:
        t = min(max((v.co.z - (LENGTH - blend) / 2) / blend, 0.0), 1.0)
        if t < 1.0:
            upper.add([v.index], 1.0 - t, 'REPLACE')
        if t > 0.0:
            lower.add([v.index], t, 'REPLACE')
    return modifier


def arm_scene(scene, around=16, rings=33, painted=False):
    """(body, armature): the tube skinned to the rig (automatic weights, or painted), bound as
    a Mesh, anchored at the shoulder (z < 0.6), its hand (z > 3.4) a handle following the Lower
    bone."""
    scene.clear_scene()
    body = tube("Arm", around, rings)
    armature = rig()
    (skin_painted if painted else skin_automatic)(body, armature)
    scene.vertex_group(body, "Shoulder", lambda co: co.z < 0.6)
    scene.vertex_group(body, "Hand", lambda co: co.z > LENGTH - 0.6)
    scene.bind(body, 'TETRAHEDRALIZE')
    body.tetdeform.anchor_group = "Shoulder"
    handle = body.tetdeform.handles.add()
    handle.vertex_group = "Hand"
    handle.control = armature
    handle.bone = "Lower"
    return body, armature


def where_the_bone_puts(obj, group, bone="Lower"):
    """(members, object-space positions) of the group's vertices moved by the bone alone."""
    armature = obj.tetdeform.handles[0].control
    members = addon.helpers.vertex_group_members(obj, group)
    m = addon.skinning.bone_motion(obj, armature, bone)
    rest = positions(obj)[members]
    return members, rest @ m[:3, :3].T + m[:3, 3]


def pose(armature, bone, degrees, axis=0):
    """Turns the bone by degrees about one of its own axes (0: X) and evaluates."""
    angles = [0.0, 0.0, 0.0]
    angles[axis] = math.radians(degrees)
    armature.pose.bones[bone].rotation_euler = angles
    bpy.context.view_layer.update()
