"""Tetrahedralization, cages, embedding and free-form deformation through a cage."""
import numpy as np
import pytest

import tetdeform as td
from conftest import cube_surface


def _surface_of(mesh):
    """The boundary of a tet mesh as a compact surface (V, F)."""
    F = td.boundary_faces(mesh.tets)
    used = np.unique(F)
    remap = np.zeros(mesh.num_vertices, dtype=np.int32)
    remap[used] = np.arange(len(used))
    return mesh.vertices[used], remap[F]


def test_tetrahedralize_keeps_the_surface_vertices_first(small_bar):
    V, F = _surface_of(small_bar[0])
    mesh = td.tetrahedralize(V, F, quality=1.5, max_relative_volume=0.001)
    assert mesh.num_surface_vertices == len(V) and mesh.num_vertices > len(V)
    assert np.array_equal(mesh.vertices[:len(V)], V)
    assert mesh.volume == pytest.approx(4.0)


def test_tetrahedralize_refuses_an_open_surface_and_suggests_a_cage():
    V, F = cube_surface(open_top=True)
    with pytest.raises(ValueError, match="cage"):
        td.tetrahedralize(V, F)
    report = td.check_surface(V, F)
    assert not report.ok and report.boundary_edges == 4


def test_surface_of_a_tet_mesh_is_closed(small_bar):
    mesh, _, _ = small_bar
    V, F = _surface_of(mesh)
    assert len(F) == 2 * 2 * (2 * 2 + 2 * 8 + 2 * 8)  # two triangles per boundary square
    assert td.check_surface(V, F).ok


@pytest.mark.parametrize("kind", ["voxel", "box", "user"])
def test_cages_embed_the_points_exactly(kind):
    V, F = cube_surface(open_top=True)
    if kind == "user":
        CV, CF = cube_surface(size=1.4)
        cage = td.cage(CV - 0.2, CF, kind="user", max_relative_volume=0.01)
    else:
        cage = td.cage(V, F, kind=kind, resolution=6)
    assert cage.num_tets > 0
    e = td.embed(cage, V)
    assert e.num_points == 8 and e.outside == 0
    assert np.allclose(e.apply(cage.vertices), V)
    assert np.allclose(e.bary.sum(axis=1), 1.0)


def test_embedding_rebuilt_from_its_arrays():
    V, F = cube_surface(open_top=True)
    cage = td.cage(V, F, resolution=4)
    e = td.embed(cage, V)
    again = td.Embedding.from_arrays(cage, e.tet, e.bary, e.vertices, e.outside)
    assert np.allclose(again.apply(cage.vertices), V)
    with pytest.raises(ValueError, match="do not match"):
        td.Embedding.from_arrays(cage, e.tet[:-1], e.bary, e.vertices)


def test_embedding_written_into_a_buffer():
    V, F = cube_surface(open_top=True)
    cage = td.cage(V, F, resolution=4)
    e = td.embed(cage, V)
    out = np.zeros((8, 3))
    assert e.apply(2 * cage.vertices, out=out) is out and np.allclose(out, 2 * V)
    with pytest.raises(ValueError, match="writable C-contiguous float64"):
        e.apply(cage.vertices, out=np.zeros((8, 3), dtype=np.float32))


def _open_box_points(n=6):
    """Points on the five faces of an open unit box (the top left out)."""
    g = np.linspace(0, 1, n)
    a, b = (x.ravel() for x in np.meshgrid(g, g))
    zero, one = np.zeros_like(a), np.ones_like(a)
    faces = [(a, b, zero), (a, zero, b), (a, one, b), (zero, a, b), (one, a, b)]
    return np.unique(np.round(np.concatenate([np.stack(f, axis=1) for f in faces]), 12), axis=0)


@pytest.mark.parametrize("as_transform", [False, True])
def test_free_form_deformation_through_a_cage(as_transform):
    P = _open_box_points()
    cage = td.cage(P, kind="box", resolution=5)
    e = td.embed(cage, P)
    anchors = np.flatnonzero(P[:, 2] < 1e-9)
    handles = np.flatnonzero(P[:, 2] > 1 - 1e-9)
    lift = np.eye(4)
    lift[:3, 3] = (0.2, 0.0, 0.3)
    targets = lift if as_transform else P[handles] + lift[:3, 3]
    result = td.deform(cage, anchors, handles, targets, embedding=e)
    assert result.ok and result.stats["inverted"] == 0
    assert result.positions.shape == cage.vertices.shape and result.points.shape == P.shape
    assert np.allclose(result.points[handles], P[handles] + lift[:3, 3], atol=1e-6)
    assert np.allclose(result.points[anchors], P[anchors], atol=1e-6)


def test_embedding_of_another_cage_is_refused(small_bar):
    mesh, _, top = small_bar
    V, F = cube_surface(open_top=True)
    cage = td.cage(V, F, resolution=4)
    e = td.embed(cage, V)
    with pytest.raises(ValueError, match="another cage"):
        td.deform(mesh, None, top, mesh.vertices[top], embedding=e)


def test_contradicting_points_in_a_coarse_cage_are_unreachable():
    # 8 corners and the centre: 200 constrained points pin every cage vertex, and the handle
    # moved by a translation the anchors forbid cannot be met exactly.
    corners = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], float)
    tets = [[8, a, b, c] for a, b, c in ((0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5), (0, 4, 5),
                                         (0, 5, 1), (2, 3, 7), (2, 7, 6), (0, 2, 6), (0, 6, 4),
                                         (1, 5, 7), (1, 7, 3))]
    cage = td.TetMesh(np.vstack([corners, [[0.5, 0.5, 0.5]]]), tets)
    P = np.random.default_rng(0).uniform(0.1, 0.9, (200, 3))
    anchors, handle = np.flatnonzero(P[:, 2] < 0.3), np.flatnonzero(P[:, 2] > 0.7)
    result = td.deform(cage, anchors, handle, P[handle] + (0, 0, 0.2), embedding=td.embed(cage, P))
    assert result.stats["status"] == "unreachable" and not result.ok
    assert np.array_equal(result.positions, cage.vertices)


def _cylinder(n=32, radius=1.0, height=2.0):
    """A prism of n sides with fan-triangulated n-gon ends (Blender's cylinder, triangulated)."""
    phi = 2 * np.pi * np.arange(n) / n
    ring = np.stack([radius * np.cos(phi), radius * np.sin(phi), np.zeros(n)], axis=1)
    V = np.concatenate([ring, ring + [0.0, 0.0, height]])
    i = np.arange(n)
    j = (i + 1) % n
    k = np.arange(1, n - 1)
    F = np.concatenate([np.stack([i, j, n + j], 1), np.stack([i, n + j, n + i], 1),
                        np.stack([np.zeros_like(k), k + 1, k], 1),
                        np.stack([np.full_like(k, n), n + k, n + k + 1], 1)])
    return V, F.astype(np.int32)


def _as_blender_hands_it_over(V, scale):
    """V turned 90 degrees about y as Blender's float32 sine and cosine make it, kept as float32
    (a rotation applied to the mesh), times an unapplied scale in double."""
    c, s = np.float32(np.cos(np.float32(np.pi / 2))), np.float32(np.sin(np.float32(np.pi / 2)))
    R = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]], dtype=np.float32)
    return (V.astype(np.float32) @ R.T).astype(np.float64) * scale


SCALES = [10.0 ** p for p in range(-4, 5)]


@pytest.mark.parametrize("scale", SCALES)
def test_check_surface_is_exact_at_every_scale(scale):
    # Before: the turned 4 x 4 x 16 bar had 15-27 "self-intersecting" pairs at 1e-4 to 0.1.
    for V, F in (_surface_of(td.bar()), _cylinder()):
        report = td.check_surface(_as_blender_hands_it_over(V, scale), F)
        assert report.ok, report.message


@pytest.mark.parametrize("scale", SCALES)
def test_check_surface_refuses_crossing_cylinders_at_every_scale(scale):
    V, F = _cylinder()
    both_V = np.concatenate([V, V + [0.7, 0.3, 0.5]])
    both_F = np.concatenate([F, F + len(V)])
    report = td.check_surface(_as_blender_hands_it_over(both_V, scale), both_F)
    reference = td.check_surface(_as_blender_hands_it_over(both_V, 1.0), both_F)
    assert report.self_intersections == reference.self_intersections > 0
    assert report.intersecting_faces.shape == (report.self_intersections, 2)
    assert np.array_equal(report.intersecting_faces, reference.intersecting_faces)
    assert report.message == reference.message
    assert "pairs of self-intersecting faces (first: the triangles through vertices" in report.message
