"""td.Session, the live-editing API: a bound problem takes update(targets) calls, stays
flip-free after each, settles on a fresh solve, and refuses bad targets with ValueErrors that
leave it as it was."""
import numpy as np
import pytest

import tetdeform as td
from conftest import bend_transform


def _settle(session, limit=200):
    for _ in range(limit):
        if session.done:
            break
        session.step(0.02)
    assert session.done


def _distance(a, b, mesh):
    diagonal = np.linalg.norm(np.ptp(mesh.vertices, axis=0))
    return float(np.linalg.norm(a - b, axis=1).max() / diagonal)


def test_a_bend_sweep_follows_flip_free_and_settles_on_a_fresh_solve(small_bar):
    mesh, bottom, top = small_bar
    session = td.Session(td.Deformation(mesh, bottom, top, np.eye(4)))
    reached = 0
    for k in range(1, 31):
        stats = session.update([bend_transform(4.0, 3.0 * k)], seconds=0.005)
        assert stats["iterations"] >= 1
        assert td.metrics(mesh, session.positions)["inverted"] == 0
        reached += stats["reached"]
    assert reached >= 25
    _settle(session)
    fresh = td.deform(mesh, bottom, top, bend_transform(4.0, 90.0))
    assert fresh.ok
    assert _distance(session.positions, fresh.positions, mesh) <= 1e-6
    result = session.result()
    assert result.ok and result.stats["inverted"] == 0


def test_a_cage_session_moves_the_embedded_points():
    from conftest import cube_surface
    V, F = cube_surface()
    V = V * [1.0, 1.0, 3.0]
    cage = td.cage(V, F, kind="box", resolution=4)
    points = np.random.default_rng(1).uniform([0, 0, 0], [1, 1, 3], (500, 3))
    points = np.r_[V, points]
    embedding = td.embed(cage, points)
    bottom = np.flatnonzero(points[:, 2] < 0.3)
    top = np.flatnonzero(points[:, 2] > 2.7)
    twist = np.eye(4)
    c, s = np.cos(np.radians(60)), np.sin(np.radians(60))
    twist[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    twist[:3, 3] = [0.5, 0.5, 0] - twist[:3, :3] @ [0.5, 0.5, 0]
    problem = td.Deformation(cage, bottom, top, np.eye(4), embedding=embedding)
    session = td.Session(problem)
    out = np.zeros((len(points), 3))
    for k in range(1, 11):
        partial = np.eye(4)
        a = np.radians(6.0 * k)
        partial[:3, :3] = [[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]]
        partial[:3, 3] = [0.5, 0.5, 0] - partial[:3, :3] @ [0.5, 0.5, 0]
        session.update([partial], seconds=0.01)
        assert td.metrics(cage, session.positions)["inverted"] == 0
        assert session.points(out=out) is out
    _settle(session)
    fresh = td.deform(cage, bottom, top, twist, embedding=embedding)
    assert _distance(session.positions, fresh.positions, cage) <= 1e-6
    moved = session.points()
    assert np.allclose(moved[top], (twist[:3, :3] @ points[top].T).T + twist[:3, 3], atol=1e-6)
    assert np.allclose(moved[bottom], points[bottom], atol=1e-6)


def test_position_targets_and_kept_groups(small_bar):
    mesh, bottom, top = small_bar
    rest = mesh.vertices
    session = td.Session(td.Deformation(mesh, None, [bottom, top], [rest[bottom], rest[top]]))
    lifted = rest[top] + [0.0, 0.3, 0.0]
    session.update([None, lifted], seconds=0.0)  # 0: until done
    assert session.done
    assert np.allclose(session.positions[top], lifted, atol=1e-6)
    assert np.allclose(session.positions[bottom], rest[bottom], atol=1e-6)


def test_bad_targets_are_refused_and_change_nothing(small_bar):
    mesh, bottom, top = small_bar
    session = td.Session(td.Deformation(mesh, bottom, top, np.eye(4)))
    session.update([bend_transform(4.0, 30.0)], seconds=0.0)
    before = session.positions.copy()
    with pytest.raises(ValueError, match="1 handle groups need a list of 1 targets"):
        session.update(bend_transform(4.0, 40.0))
    with pytest.raises(ValueError, match="transform of handle 0"):
        session.update([np.full((4, 4), np.nan)])
    with pytest.raises(ValueError, match="seconds must be >= 0"):
        session.step(-1.0)
    with pytest.raises(ValueError, match="binds a Deformation"):
        td.Session(mesh)
    assert np.array_equal(session.positions, before)
    assert session.done


def test_a_flat_start_is_refused(small_bar):
    mesh, bottom, top = small_bar
    flat = mesh.vertices.copy()
    flat[:, 2] = 0.0
    with pytest.raises(ValueError, match="inverted or flat"):
        td.Session(td.Deformation(mesh, bottom, top, np.eye(4), start=flat))
