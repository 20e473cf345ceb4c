"""Issue 11: solves that were slow or stalled on denser inputs than the bar (items 15 and 16)."""
import numpy as np
import pytest

import tetdeform as td
from conftest import NUMERICAL


def uv_sphere(segments, rings, radius=1.0):
    """The surface of Blender's primitive_uv_sphere_add: poles as single vertices with triangle
    fans, the quads between rings split into two triangles."""
    theta = np.pi * np.arange(1, rings) / rings
    phi = 2 * np.pi * np.arange(segments) / segments
    t, p = np.meshgrid(theta, phi, indexing="ij")
    ring = np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], -1).reshape(-1, 3)
    V = np.vstack([[0, 0, 1], ring, [0, 0, -1]]) * radius
    south = len(V) - 1

    def at(r, s):
        return 1 + r * segments + s % segments

    s = np.arange(segments)
    F = [np.stack([np.zeros_like(s), at(0, s), at(0, s + 1)], 1),
         np.stack([np.full_like(s, south), at(rings - 2, s + 1), at(rings - 2, s)], 1)]
    for r in range(rings - 2):
        F += [np.stack([at(r, s), at(r + 1, s), at(r + 1, s + 1)], 1),
              np.stack([at(r, s), at(r + 1, s + 1), at(r, s + 1)], 1)]
    return V, np.vstack(F).astype(np.int32)


@pytest.fixture(scope="module")
def sphere_cage():
    """A 64 x 32 UV sphere embedded in its voxel cage, vertices ordered by height."""
    V, F = uv_sphere(64, 32)
    cage = td.cage(V, F, kind="voxel", resolution=16)
    return V, cage, td.embed(cage, V), np.argsort(V[:, 2], kind="stable")


@pytest.mark.parametrize("points", [20, pytest.param(100, marks=NUMERICAL),
                                    pytest.param(500, marks=NUMERICAL)])
def test_cage_edit_with_many_points_keeps_the_coarse_grid(sphere_cage, points):
    # Item 16: with point rows CG ran block Jacobi alone (the coarse grid was switched off) and
    # the null space came from one dense SVD of all rows.
    V, cage, embedding, order = sphere_cage
    anchors, handles = order[:points], order[::-1][:points]
    r = td.deform(cage, anchors, handles, V[handles] + (0.0, 0.0, 0.5), embedding=embedding,
                  linear="cg", max_iterations=5)
    assert r.stats["linear_solver"] == "cg+coarse"
    assert r.stats["status"] in ("converged", "iteration_limit")
    assert r.stats["targets_reached"]
    assert r.stats["inverted"] == 0
    assert r.stats["handle_error"] < 1e-6 * 2.0
    assert np.abs(r.points[handles] - (V[handles] + (0.0, 0.0, 0.5))).max() < 1e-6
