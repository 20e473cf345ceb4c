"""Weights painted on the object's vertices reach every tet vertex (regions.py)."""
import numpy as np

import tetdeform as td
from tetdeform import regions


def _bar_surface_mesh():
    """A 1 x 1 x 4 bar's surface, filled by TetGen with interior vertices."""
    bar = td.bar((4, 4, 16), (1.0, 1.0, 4.0))
    faces = td.boundary_faces(bar.tets)
    used = np.unique(faces)
    remap = np.zeros(bar.num_vertices, dtype=np.int32)
    remap[used] = np.arange(len(used))
    V = bar.vertices[used]
    return V, td.tetrahedralize(V, remap[faces], max_volume=0.002)


def test_mesh_bind_fills_the_interior_harmonically():
    V, mesh = _bar_surface_mesh()
    painted = (V[:, 2] > 2.0).astype(float)
    w = regions.tet_vertex_weights(mesh, painted)
    assert mesh.num_vertices > len(V)
    np.testing.assert_array_equal(w[:len(V)], painted)
    z = mesh.vertices[len(V):, 2]
    inner = w[len(V):]
    assert inner.min() >= 0.0 and inner.max() <= 1.0
    assert (inner[z > 2.6] > 0.9).all() and (inner[z < 1.4] < 0.1).all()


def test_cage_vertices_take_the_mean_of_their_points():
    V, mesh = _bar_surface_mesh()
    cage = td.cage(V, _surface_faces(mesh, len(V)), kind="voxel", resolution=8)
    embedding = td.embed(cage, V)
    w = regions.tet_vertex_weights(cage, np.ones(len(V)), embedding)
    np.testing.assert_allclose(w, 1.0)
    z = cage.vertices[:, 2]
    w = regions.tet_vertex_weights(cage, (V[:, 2] > 2.0).astype(float), embedding)
    assert (w[z > 3.2] > 0.9).all() and (w[z < 0.8] < 0.1).all()


def _surface_faces(mesh, count):
    faces = td.boundary_faces(mesh.tets)
    assert faces.max() < count  # TetGen puts no Steiner points on the surface
    return faces
