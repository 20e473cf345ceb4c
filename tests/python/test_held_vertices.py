"""Embedded anchors and transform handles: cage tets whose points span them are held by their
vertices outright, which is the same constraint as a row per point, only cheaper."""
import numpy as np

import tetdeform as td
from tetdeform.api.deform import held_cage_vertices


def dense_slab(n=40):
    """A grid of n x n x 4 points in the box [0,1] x [0,1] x [0,0.3] (many points per tet)."""
    g = np.linspace(0.0, 1.0, n)
    x, y, z = np.meshgrid(g, g, np.linspace(0.0, 0.3, 4), indexing="ij")
    return np.c_[x.ravel(), y.ravel(), z.ravel()]


def test_spanning_points_hold_their_tets_and_the_solve_meets_every_point():
    points = dense_slab()
    cage = td.cage(points, kind="box", resolution=4)
    embedding = td.embed(cage, points)
    left = np.flatnonzero(points[:, 0] < 0.2)
    right = np.flatnonzero(points[:, 0] > 0.8)
    (held_left, rest_left), (held_right, rest_right) = held_cage_vertices(
        embedding, [left, right])
    assert len(held_left) > 0 and len(held_right) > 0
    assert len(rest_left) < len(left) and len(rest_right) < len(right)
    assert not np.intersect1d(held_left, held_right).size
    turn = np.eye(4)
    a = np.radians(20)
    turn[:3, :3] = [[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]]
    turn[:3, 3] = (0.1, 0.0, 0.05)
    result = td.deform(cage, left, right, turn, embedding=embedding)
    assert result.ok and result.stats["inverted"] == 0
    moved = points[right] @ turn[:3, :3].T + turn[:3, 3]
    assert np.abs(result.points[right] - moved).max() < 1e-9
    assert np.abs(result.points[left] - points[left]).max() < 1e-9


def test_flat_points_keep_their_rows():
    """Points on one plane have rank 3 in their tets: no vertex is held, every row stays."""
    g = np.linspace(0.05, 0.95, 20)
    x, y = np.meshgrid(g, g, indexing="ij")
    points = np.c_[x.ravel(), y.ravel(), np.full(x.size, 0.5)]
    cage = td.cage(np.r_[points, [[0, 0, 0], [1, 1, 1]]], kind="box", resolution=3)
    embedding = td.embed(cage, points)
    everything = np.arange(len(points))
    [(held, others)] = held_cage_vertices(embedding, [everything])
    assert len(held) == 0 and len(others) == len(points)
