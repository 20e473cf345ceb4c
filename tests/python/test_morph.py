"""compatible_state, fit_cage, interpolate and morph_sequence: input checks, the twist morphs
(every sample flip-free, twist t * angle, volume the ends' blend), and the peers measured on the
same pairs: the linear blend (Blender's shape keys) and ARAP interpolation (Alexa et al. 2000).
The peer table is written to $TETDEFORM_MORPH_REPORT (default build/morph_peers.md)."""
import os
import pathlib

import numpy as np
import pytest

import tetdeform as td
from conftest import NUMERICAL, bend_transform
from morph_peers import ArapInterpolation, face_turn, inverted, linear_blend, volume

LENGTH = 12.0  # the slender bar of the native tests: 1 x 1 x 12, 3 x 3 x 36 cubes
REPORT = pathlib.Path(os.environ.get(
    "TETDEFORM_MORPH_REPORT", pathlib.Path(__file__).resolve().parents[2] / "build" /
    "morph_peers.md"))


def surface_first(mesh):
    """mesh with its boundary vertices renumbered first (the layout of a mesh bind)."""
    surface = np.unique(td.boundary_faces(mesh.tets))
    order = np.r_[surface, np.setdiff1d(np.arange(mesh.num_vertices), surface)]
    new = np.empty_like(order)
    new[order] = np.arange(len(order))
    return td.TetMesh(mesh.vertices[order], new[mesh.tets], num_surface_vertices=len(surface))


def twist(X, degrees, length):
    """Blender's Simple Deform twist about the bar axis: turn proportional to height."""
    a = np.radians(degrees) * X[:, 2] / length
    x, y = X[:, 0] - 0.5, X[:, 1] - 0.5
    return np.c_[0.5 + np.cos(a) * x - np.sin(a) * y, 0.5 + np.sin(a) * x + np.cos(a) * y,
                 X[:, 2]]


@pytest.fixture(scope="module")
def slender():
    mesh = surface_first(td.bar((3, 3, 36), (1.0, 1.0, LENGTH)))
    z = mesh.vertices[:, 2]
    return mesh, np.flatnonzero(z < 1e-9), np.flatnonzero(z > LENGTH - 1e-9)


@pytest.fixture(scope="module")
def twisted(slender):
    mesh = slender[0]
    n = mesh.num_surface_vertices
    return {deg: td.compatible_state(mesh, twist(mesh.vertices[:n], deg, LENGTH)).positions
            for deg in (180, 360, 720)}


# --- input checks ---------------------------------------------------------------------------

def test_inputs_are_checked(slender, twisted):
    mesh, bottom, _ = slender
    M0, M1 = mesh.vertices, twisted[180]
    with pytest.raises(ValueError, match="strictly increasing"):
        td.morph_sequence(mesh, [M0, M1], [0.0, 0.5, 0.5])
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        td.morph_sequence(mesh, [M0, M1], [0.0, 1.5])
    with pytest.raises(ValueError, match="at least two"):
        td.morph_sequence(mesh, [M0], [0.0])
    with pytest.raises(ValueError, match="state 1 must have"):
        td.morph_sequence(mesh, [M0, M1[:-1]], [0.5])
    mirrored = M0 * [-1, 1, 1]
    with pytest.raises(ValueError, match="state 1 is not flip-free"):
        td.interpolate(mesh, [M0, mirrored], [0.5, 0.5])
    with pytest.raises(ValueError, match="non-collinear"):
        td.morph_sequence(mesh, [M0, M1], [0.5], anchors=bottom[:2])
    with pytest.raises(ValueError, match="weights"):
        td.interpolate(mesh, [M0, M1], [0.0, 0.0])
    with pytest.raises(ValueError, match="no barrier"):
        td.compatible_state(mesh, M0[:mesh.num_surface_vertices], metric="arap")
    with pytest.raises(ValueError, match="surface_targets must have"):
        td.compatible_state(mesh, M0[:10])
    with pytest.raises(ValueError, match="unknown solver option"):
        td.interpolate(mesh, [M0, M1], [0.5, 0.5], bogus=1)


def test_compatible_state_reports_where_no_interior_exists(slender):
    mesh = slender[0]
    n = mesh.num_surface_vertices
    with pytest.raises(ValueError, match=r"the target surface is inside out \(mirrored\)"):
        td.compatible_state(mesh, mesh.vertices[:n] * [-1, 1, 1], max_outer=5)
    folded = mesh.vertices[:n].copy()
    folded[folded[:, 2] > 8.0, 2] -= 6.0  # the top third pushed down into the bar
    with pytest.raises(ValueError, match=r"the target surface intersects itself: \d+ pairs of its "
                                         r"faces meet, first the triangles through vertices "
                                         r"\d+ \d+ \d+ and \d+ \d+ \d+; \d+ tets stay inverted "
                                         r"\(first: tet \d+ with vertices"):
        td.compatible_state(mesh, folded, max_outer=5)


def test_compatible_state_twist_360(slender, twisted):
    mesh = slender[0]
    n = mesh.num_surface_vertices
    X = twisted[360]
    np.testing.assert_array_equal(X[:n], twist(mesh.vertices[:n], 360, LENGTH))
    assert td.metrics(mesh, X)["inverted"] == 0


def test_fit_cage_residual_is_what_blends_in():
    dense = td.bar((4, 4, 16), (1.0, 1.0, 4.0))
    cage = td.bar((2, 2, 8), (1.0, 1.0, 4.0))
    e = td.embed(cage, dense.vertices)
    targets = twist(dense.vertices, 180, 4.0)
    fit = td.fit_cage(cage, e, targets)
    assert fit.stats["inverted"] == 0
    np.testing.assert_allclose(fit.residual, targets - e.apply(fit.positions), atol=1e-12)
    assert fit.stats["residual"] == pytest.approx(np.linalg.norm(fit.residual, axis=1).max())
    assert fit.stats["residual"] < 0.15
    with pytest.raises(ValueError, match="Embedding made for this cage"):
        td.fit_cage(dense, e, targets)


# --- interpolation --------------------------------------------------------------------------

def test_interpolate_three_states(slender, twisted):
    mesh, bottom, top = slender
    n = mesh.num_surface_vertices
    minus = td.compatible_state(mesh, twist(mesh.vertices[:n], -180, LENGTH)).positions
    r = td.interpolate(mesh, [mesh.vertices, twisted[180], minus], [0, 1, 1], anchors=bottom)
    assert r.ok and r.stats["inverted"] == 0
    R0 = mesh.vertices
    assert abs(np.degrees(face_turn(R0, r.positions, top, 0.0))) < 1.0


def test_morph_progress_cancels_and_keeps_samples(slender, twisted):
    mesh = slender[0]
    seen = []
    m = td.morph_sequence(mesh, [mesh.vertices, twisted[180]], np.linspace(0, 1, 5),
                          progress=lambda i, n: seen.append((i, n)) or i < 2)
    assert m.status == "cancelled" and len(m.positions) == 2 and seen == [(1, 5), (2, 5)]


def _measure(R0, T, X_of_t, samples, top, bottom, degrees=None):
    """Per sample: inverted tets, volume, twist (degrees, unwrapped along the sequence)."""
    rows, turn_top, turn_bottom = [], 0.0, 0.0
    for t, X in zip(samples, X_of_t):
        row = {"t": t, "inverted": inverted(X, T), "volume": volume(X, T)}
        if degrees is not None:
            turn_top = face_turn(R0, X, top, turn_top)
            turn_bottom = face_turn(R0, X, bottom, turn_bottom)
            row["twist"] = np.degrees(turn_top - turn_bottom)
        rows.append(row)
    return rows


def _summary(name, method, rows, v0, v1, degrees):
    inv = sum(r["inverted"] for r in rows)
    vol = max(abs(r["volume"] - ((1 - r["t"]) * v0 + r["t"] * v1)) / ((1 - r["t"]) * v0 +
                                                                       r["t"] * v1) for r in rows)
    tw = (max(abs(r["twist"] - r["t"] * degrees) for r in rows) if degrees is not None else None)
    return {"pair": name, "method": method, "inverted": inv, "worst_samples": sum(
        r["inverted"] > 0 for r in rows), "volume_error": vol, "twist_error": tw}


@NUMERICAL
def test_twist_morphs_and_peers(slender, twisted):
    """LSD + continuation against the linear blend and ARAP interpolation on the same pairs."""
    mesh, bottom, top = slender
    R0, T = mesh.vertices, mesh.tets
    samples = np.round(np.arange(21) * 0.05, 12)
    table = []
    pairs = [(f"twist {d}", R0, twisted[d], d, mesh, bottom, top) for d in (180, 360, 720)]
    bend_bar = surface_first(td.bar((4, 4, 16), (1.0, 1.0, 4.0)))
    z = bend_bar.vertices[:, 2]
    b_bottom, b_top = np.flatnonzero(z < 1e-9), np.flatnonzero(z > 4 - 1e-9)
    spin = np.eye(4)
    c, s = np.cos(np.pi / 2), np.sin(np.pi / 2)
    spin[:2, :2] = [[c, -s], [s, c]]
    spin[:2, 3] = [0.5 - 0.5 * c + 0.5 * s, 0.5 - 0.5 * s - 0.5 * c]
    bent = td.deform(bend_bar, b_bottom, b_top, bend_transform(4.0, 90) @ spin)
    assert bent.ok
    pairs.append(("bend 90 + twist 90", bend_bar.vertices, bent.positions, None, bend_bar,
                  b_bottom, b_top))
    for name, M0, M1, degrees, m_mesh, m_bottom, m_top in pairs:
        Tm = m_mesh.tets
        v0, v1 = volume(M0, Tm), volume(M1, Tm)
        lsd = td.morph_sequence(m_mesh, [M0, M1], samples, anchors=m_bottom)
        assert lsd.ok, lsd.message
        assert all(st["inverted"] == 0 for st in lsd.stats)
        np.testing.assert_array_equal(lsd.positions[0], M0)
        np.testing.assert_array_equal(lsd.positions[-1], M1)
        rows = _measure(M0, Tm, lsd.positions, samples, m_top, m_bottom, degrees)
        table.append(_summary(name, "LSD + continuation", rows, v0, v1, degrees))
        if degrees is not None:
            for r in rows:
                assert abs(r["twist"] - r["t"] * degrees) <= max(0.01 * degrees, 2.0), r
        for r in rows:
            blend = (1 - r["t"]) * v0 + r["t"] * v1
            assert abs(r["volume"] - blend) <= 0.02 * blend, r
        table[-1]["seconds"] = lsd.total_seconds
        table[-1]["iterations"] = max(st["iterations"] for st in lsd.stats)
        rows = _measure(M0, Tm, [linear_blend(M0, M1, t) for t in samples], samples, m_top,
                        m_bottom, degrees)
        table.append(_summary(name, "linear blend", rows, v0, v1, degrees))
        arap = ArapInterpolation(M0, M1, Tm, anchors=m_bottom)
        rows = _measure(M0, Tm, [arap(t) for t in samples], samples, m_top, m_bottom, degrees)
        table.append(_summary(name, "ARAP interpolation", rows, v0, v1, degrees))
    by = {(r["pair"], r["method"]): r for r in table}
    # The peers break where the states differ by a full turn; LSD does not.
    for d in (360, 720):
        assert by[(f"twist {d}", "linear blend")]["twist_error"] > 0.25 * d
        assert by[(f"twist {d}", "ARAP interpolation")]["twist_error"] > 0.25 * d
    lines = ["| pair | method | inverted tets (all samples) | samples with inversions | "
             "worst volume error | worst twist error (deg) | max iterations | seconds |",
             "|---|---|---|---|---|---|---|---|"]
    for r in table:
        tw = "-" if r["twist_error"] is None else f"{r['twist_error']:.1f}"
        its = r.get("iterations", "-")
        sec = f"{r['seconds']:.2f}" if "seconds" in r else "-"
        lines.append(f"| {r['pair']} | {r['method']} | {r['inverted']} | {r['worst_samples']} | "
                     f"{100 * r['volume_error']:.2f}% | {tw} | {its} | {sec} |")
    REPORT.parent.mkdir(parents=True, exist_ok=True)
    REPORT.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
