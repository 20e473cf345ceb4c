"""The plain-Python API: deform, metrics, constraints, callbacks, and the checks that turn bad
input into clear ValueErrors before the native solver sees it."""
import subprocess
import sys
import threading

import numpy as np
import pytest

import tetdeform as td
from conftest import bend_transform


def test_import_does_not_need_bpy():
    code = "import sys, tetdeform; assert 'bpy' not in sys.modules; print(tetdeform.deform)"
    subprocess.run([sys.executable, "-c", code], check=True, capture_output=True)


def test_mesh_arrays_are_read_only_views(small_bar):
    mesh, _, _ = small_bar
    first, again = mesh.vertices, mesh.vertices
    assert first.__array_interface__["data"][0] == again.__array_interface__["data"][0]
    assert not first.flags.writeable and first.dtype == np.float64 and mesh.tets.dtype == np.int32
    assert mesh.volume == pytest.approx(4.0)


def test_bend_with_a_transform_keeps_volume_and_orientation(bar):
    mesh, bottom, top = bar
    M = bend_transform(6.0, 90)
    result = td.deform(mesh, bottom, top, M)
    s = result.stats
    assert result.ok and s["status"] == "converged"
    assert s["inverted"] == 0 and s["min_det"] > 0
    assert abs(s["volume_ratio"] - 1) < 0.01
    assert s["handle_error"] < 1e-9
    expected = mesh.vertices[top] @ M[:3, :3].T + M[:3, 3]
    assert np.allclose(result.positions[top], expected, atol=1e-9)
    assert np.allclose(result.positions[bottom], mesh.vertices[bottom])
    assert len(result.tet_energy) == mesh.num_tets and len(result.energy_history) == s["iterations"]


def test_handles_as_target_positions(small_bar):
    mesh, bottom, top = small_bar
    targets = mesh.vertices[top] + (0.3, 0.0, 0.5)
    result = td.deform(mesh, bottom, top, targets)
    assert result.ok
    assert np.allclose(result.positions[top], targets, atol=1e-9)
    assert result.stats["volume_ratio"] > 1  # pulled longer


def test_several_handle_groups_and_no_anchors(small_bar):
    mesh, bottom, top = small_bar
    down, up = mesh.vertices[bottom] - (0, 0, 0.2), mesh.vertices[top] + (0, 0, 0.2)
    result = td.deform(mesh, None, [bottom, top], [down, up])
    assert result.ok
    assert np.allclose(result.positions[bottom], down) and np.allclose(result.positions[top], up)


def test_half_turn_twist_is_reached(bar):
    mesh, bottom, top = bar
    twist = np.eye(4)
    twist[:2, :2] = [[-1, 0], [0, -1]]  # 180 degrees about the bar's axis x = y = 0.5
    twist[:2, 3] = (1.0, 1.0)
    result = td.deform(mesh, bottom, top, twist)
    assert result.ok and result.stats["inverted"] == 0


@pytest.mark.parametrize("metric", ["lsd", "imr", "arap"])
def test_every_metric_bends_without_inverting(small_bar, metric):
    mesh, bottom, top = small_bar
    result = td.deform(mesh, bottom, top, bend_transform(4.0, 60), metric=metric)
    assert result.ok and result.stats["inverted"] == 0


def test_paper_mode(small_bar):
    mesh, bottom, top = small_bar
    result = td.deform(mesh, bottom, top, bend_transform(4.0, 45), mode="paper")
    assert result.ok and result.stats["linear_solver"] == "cg" and result.stats["inverted"] == 0


def test_metrics_of_rest_and_of_a_scaling(small_bar):
    mesh, _, _ = small_bar
    rest = td.metrics(mesh, mesh.vertices)
    assert rest["volume_ratio"] == pytest.approx(1.0) and rest["inverted"] == 0
    assert rest["stretch"] == pytest.approx(1.0) and rest["min_det"] == pytest.approx(1.0)
    doubled = td.metrics(mesh, 2 * mesh.vertices)
    assert doubled["volume_ratio"] == pytest.approx(8.0)


def test_metrics_count_inverted_tets(small_bar):
    mesh, _, _ = small_bar
    mirrored = mesh.vertices * (-1.0, 1.0, 1.0)
    m = td.metrics(mesh, mirrored)
    assert m["inverted"] == mesh.num_tets and m["min_det"] < 0
    assert np.isinf(m["tet_energy"]).all()  # LSD is a barrier


def test_vertex_distortion_is_zero_at_rest(small_bar):
    mesh, bottom, top = small_bar
    rest = td.metrics(mesh, mesh.vertices)
    assert np.allclose(td.vertex_distortion(mesh, rest["tet_energy"]), 0.0, atol=1e-9)
    bent = td.deform(mesh, bottom, top, bend_transform(4.0, 90))
    distortion = td.vertex_distortion(mesh, bent.tet_energy)
    assert distortion.shape == (mesh.num_vertices,)
    assert (distortion >= 0).all() and distortion.max() > 0


def test_cancel_token_stops_the_solve(small_bar):
    mesh, bottom, top = small_bar
    token = td.CancelToken()
    token.cancel()
    result = td.deform(mesh, bottom, top, bend_transform(4.0, 90), cancel=token)
    assert result.stats["status"] == "cancelled" and not result.ok
    assert np.array_equal(result.positions, mesh.vertices)


def test_progress_callback_sees_iterations_and_can_stop(small_bar):
    mesh, bottom, top = small_bar
    seen = []
    result = td.deform(mesh, bottom, top, bend_transform(4.0, 90),
                       progress=lambda it, energy: seen.append((it, energy)) or len(seen) < 2)
    assert [it for it, _ in seen] == [1, 2]
    assert result.stats["status"] == "cancelled"


def test_progress_callback_exception_reaches_the_caller(small_bar):
    mesh, bottom, top = small_bar

    def fail(_it, _e):
        raise KeyError("from the callback")

    with pytest.raises(KeyError, match="from the callback"):
        td.deform(mesh, bottom, top, bend_transform(4.0, 90), progress=fail)


def test_solve_releases_the_gil(bar):
    mesh, bottom, top = bar
    problem = td.Deformation(mesh, bottom, top, bend_transform(6.0, 90))
    done = threading.Event()
    worker = threading.Thread(target=lambda: (problem.solve(), done.set()))
    worker.start()
    spins = 0
    while not done.is_set():
        spins += 1
    worker.join()
    assert spins > 1000


def test_unreachable_target_is_a_status_not_an_exception(bar):
    mesh, bottom, _ = bar
    block = np.flatnonzero(mesh.vertices[:, 2] > 5.4)
    mirror = np.diag([-1.0, 1.0, 1.0, 1.0])
    mirror[0, 3] = 1.0  # a solid block of handle vertices mirrored: its tets would invert
    result = td.deform(mesh, bottom, block, mirror, max_iterations=30)
    assert not result.ok and not result.stats["targets_reached"]
    assert np.array_equal(result.positions, mesh.vertices)


# --- input checks -------------------------------------------------------------------------

def test_tet_mesh_checks(small_bar):
    mesh, _, _ = small_bar
    V, T = mesh.vertices, mesh.tets
    with pytest.raises(ValueError, match=r"shape \(n, 3\)"):
        td.TetMesh(V[:, :2], T)
    with pytest.raises(ValueError, match="not finite"):
        td.TetMesh(np.where(np.arange(len(V))[:, None] == 3, np.nan, V), T)
    with pytest.raises(ValueError, match="outside"):
        td.TetMesh(V, np.vstack([T, [[0, 1, 2, len(V)]]]))
    with pytest.raises(ValueError, match="repeats a vertex"):
        td.TetMesh(V, np.vstack([T, [[0, 1, 1, 2]]]))
    with pytest.raises(ValueError, match="integer"):
        td.TetMesh(V, T + 0.5)


def test_native_errors_arrive_as_value_errors():
    flat = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], float)  # zero volume
    with pytest.raises(ValueError, match="(?i)volume|degenerate"):
        td.TetMesh(flat, [[0, 1, 2, 3]])


_MOVED = None  # targets placeholder: the top vertices moved a little


@pytest.mark.parametrize("anchors, handles, targets, match", [
    ([0, 0], "top", _MOVED, "more than once"),
    ([-1], "top", _MOVED, "outside"),
    ([10 ** 6], "top", _MOVED, "outside"),
    ([0.5], "top", _MOVED, "integer"),
    ("top", "top", _MOVED, "both the anchors and handle 0"),
    (None, [], _MOVED, "no vertices"),
    (None, "top", lambda n: np.zeros((n - 1, 3)), "must have"),
    (None, "top", lambda n: np.full((n, 3), np.inf), "not finite"),
    (None, "top", lambda n: np.ones((4, 4)), "affine"),
    (None, "top", lambda n: np.diag([0, 0, 0, 1.0]), "singular"),
])
def test_constraint_checks(small_bar, anchors, handles, targets, match):
    mesh, _, top = small_bar

    def pick(indices):
        return top if isinstance(indices, str) else indices

    targets = mesh.vertices[top] + 0.1 if targets is _MOVED else targets(len(top))
    with pytest.raises(ValueError, match=match):
        td.deform(mesh, pick(anchors), pick(handles), targets)


def test_handle_groups_must_not_overlap_each_other(small_bar):
    mesh, bottom, top = small_bar
    with pytest.raises(ValueError, match="handle 0 and handle 1"):
        td.deform(mesh, bottom, [top, top[:3]], [mesh.vertices[top], mesh.vertices[top[:3]]])


def test_option_and_metric_checks(small_bar):
    mesh, bottom, top = small_bar
    targets = mesh.vertices[top]
    with pytest.raises(ValueError, match="unknown metric"):
        td.deform(mesh, bottom, top, targets, metric="elastic")
    with pytest.raises(ValueError, match="unknown solver option"):
        td.deform(mesh, bottom, top, targets, max_iter=3)
    with pytest.raises(ValueError, match="wrong type"):
        td.deform(mesh, bottom, top, targets, max_iterations="many")
    with pytest.raises(ValueError, match="solver mode"):
        td.deform(mesh, bottom, top, targets, mode="gauss")
    with pytest.raises(ValueError, match="must be a TetMesh"):
        td.deform(mesh.vertices, bottom, top, targets)
    with pytest.raises(ValueError, match="rows"):
        td.deform(mesh, bottom, top, targets, start=mesh.vertices[:-1])
