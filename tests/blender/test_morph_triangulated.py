"""Morph of a triangulated bar (issue 18): a cube scaled to 1 x 1 x 7, bisected into a 4 x 4 x 28
grid of quads and triangulated (bmesh.ops.triangulate, as many imported meshes come), Simple
Deform twists of 180, 360 and 720 degrees applied as shape keys, Bind and Morph with the
defaults: each succeeds, every in-between flip-free, the last one the key. A bind made without interior vertices (as before
Bind added them across thin parts) is refused with the advice to bind again, which then works."""
import os
import sys

import bmesh
import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import support  # noqa: E402
from support import addon, check, expect_error, helpers, positions, scene  # noqa: E402

animation_io, morph = addon.animation_io, addon.morph


def triangulated_bar():
    """The object: 482 vertices, 960 triangles, centred at the origin."""
    bpy.ops.mesh.primitive_cube_add(size=1.0)
    obj = bpy.context.active_object
    obj.name = "Triangulated Bar"
    bm = bmesh.new()
    bm.from_mesh(obj.data)
    bmesh.ops.scale(bm, vec=(1.0, 1.0, 7.0), verts=bm.verts)
    cuts = [((c, 0, 0), (1, 0, 0)) for c in (-0.25, 0.0, 0.25)]
    cuts += [((0, c, 0), (0, 1, 0)) for c in (-0.25, 0.0, 0.25)]
    cuts += [((0, 0, -3.5 + 0.25 * k), (0, 0, 1)) for k in range(1, 28)]
    for co, no in cuts:
        bmesh.ops.bisect_plane(bm, geom=bm.verts[:] + bm.edges[:] + bm.faces[:], plane_co=co,
                               plane_no=no)
    bmesh.ops.triangulate(bm, faces=bm.faces[:])
    bm.to_mesh(obj.data)
    bm.free()
    obj.data.update()
    return obj


def morph_to(obj, key):
    settings = obj.tetdeform_morph
    settings.targets.clear()
    settings.targets.add().shape_key = key
    scene.activate(obj)
    bpy.ops.object.tetdeform_morph()


def morph_succeeds(obj, key, tet_mesh):
    s = obj.tetdeform_morph
    check(s.stat_inverted == 0 and s.stat_min_det > 0,
          f"Morph: {s.stat_samples} samples in {s.stat_seconds:.2f} s, 0 inverted tets (min det "
          f"J over all samples {s.stat_min_det:.3f})")
    names = animation_io.owned_keys(obj, s.name)
    check(len(names) == s.stat_samples - 1 and len(names) >= s.inbetweens + 1,
          f"{len(names)} in-between keys ({s.stat_added} added for the crossfade)")
    last = np.abs(positions(obj, names[-1]) - positions(obj, key)).max()
    check(last < 1e-6, f"the last in-between is the twist ({last:.1e})")
    print(f"  ({tet_mesh.num_vertices} tet vertices, {tet_mesh.num_surface_vertices} on the "
          f"surface, {tet_mesh.num_tets} tets)")


def main():
    print("morph: a triangulated 1 x 1 x 7 bar twisted 180, 360 and 720 degrees")
    scene.clear_scene()
    bar = triangulated_bar()
    check(len(bar.data.vertices) == 482 and all(len(p.vertices) == 3 for p in bar.data.polygons),
          f"{len(bar.data.vertices)} vertices, {len(bar.data.polygons)} triangles")
    rest = positions(bar)
    twists = {}
    for degrees in (180, 360, 720):
        scene.simple_deform_key(bar, 'TWIST', degrees)
        # The helper returns the modifier's name, which a second key of one method repeats:
        # the new key is the last one.
        key = bar.data.shape_keys.key_blocks[-1]
        key.name = twists[degrees] = f"Twist {degrees}"

    # A bind as Bind made it before interior vertices: TetGen's tets, none added.
    V, F = helpers.object_surface(bar)
    helpers.store_bind(bar, 'TETRAHEDRALIZE', addon.api.tetrahedralize(V, F, quality=0), None)
    expect_error(lambda: morph_to(bar, twists[360]), "Press Bind again")
    check(not animation_io.owned_keys(bar, bar.tetdeform_morph.name), "no keys were made")

    scene.bind(bar, 'TETRAHEDRALIZE')
    tet_mesh, _embedding, _rest = addon.stored_bind.load_current_bind(bar)
    check(tet_mesh.num_surface_vertices == 482 and tet_mesh.num_vertices > 482 + 40,
          "Bind adds interior vertices across the bar")
    for degrees, key in twists.items():
        print(f"morph: Basis -> twist {degrees}")
        morph_to(bar, key)
        morph_succeeds(bar, key, tet_mesh)
    check(np.array_equal(positions(bar), rest), "the mesh is unchanged")


main()
print("test_morph_triangulated: all checks passed")
