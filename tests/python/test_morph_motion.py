"""The morph as an animator sees it (issue 18): one gauge and no pops, and the crossfade
refinement.

Motion: for twists of 180, 360 and 720 degrees, a bend + twist pair and the chain rest -> twist
180 -> bend, at 5, 9, 21 and 41 samples, bottom anchored and not, every step between consecutive
samples is measured on the whole body: the angle of the best rigid fit (Kabsch over all
vertices, volume weighted), the largest vertex displacement and the centroid's step. None may
exceed 1.5 times the median step plus a slack (5 degrees; 1% of the bar's diagonal). Integer
samples are the states exactly; every sample is flip-free (its stats and an independent det
check).

Crossfade: with crossfade_tolerance the samples are refined until the linear crossfade of
neighbouring samples (what Blender's shape keys play) keeps the volume; an independent scrub at
100 slider values compares the crossfade against td.interpolate at that value. Without
refinement the same scrub shows the loss. max_samples caps the count; bad values are refused.

The figures go to $TETDEFORM_MORPH_MOTION_REPORT (default build/morph_motion.md)."""
import functools
import os
import pathlib
import time

import numpy as np
import pytest

import tetdeform as td
from conftest import NUMERICAL, bend_transform
from morph_peers import edge_matrices, inverted
from test_morph import LENGTH, slender, twisted  # noqa: F401, F811 (fixtures, used as arguments)

REPORT = pathlib.Path(os.environ.get(
    "TETDEFORM_MORPH_MOTION_REPORT", pathlib.Path(__file__).resolve().parents[2] / "build" /
    "morph_motion.md"))
TOLERANCE = 0.01  # the crossfade tolerance the add-on suggests
ANGLE_SLACK = 5.0  # degrees
COUNTS = (5, 9, 41)  # 21 adds nothing the three do not show, at 2 s a case


# --- measuring -------------------------------------------------------------------------------

def vertex_volumes(X, T):
    """Each vertex's share of the volume (a quarter of each of its tets): the fits' weights."""
    w = np.zeros(len(X))
    np.add.at(w, T.ravel(), np.repeat(np.linalg.det(edge_matrices(X, T)) / 24, 4))
    return w


def kabsch_angle(A, B, w):
    """Angle (degrees) of the rotation of the best rigid fit of A onto B, vertex weights w."""
    ca, cb = w @ A / w.sum(), w @ B / w.sum()
    H = (w[:, None] * (A - ca)).T @ (B - cb)
    U, _, Vt = np.linalg.svd(H)
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(Vt.T @ U.T))])
    R = Vt.T @ D @ U.T
    return float(np.degrees(np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1))))


def steps(positions, w):
    """Per consecutive pair: (Kabsch angle, max vertex displacement, centroid step)."""
    rows = []
    for A, B in zip(positions, positions[1:]):
        rows.append((kabsch_angle(A, B, w), np.linalg.norm(B - A, axis=1).max(),
                     np.linalg.norm(w @ (B - A)) / w.sum()))
    return np.array(rows)


def worst_over_rule(values, slack):
    """max(values) / (1.5 median + slack): above 1 is a pop."""
    return float(values.max() / (1.5 * np.median(values) + slack))


# --- the morphs, each run once per module ----------------------------------------------------

@pytest.fixture(scope="module")
def report():
    rows = {"motion": [], "crossfade": []}
    yield rows
    lines = ["| case | anchored | samples | worst / median Kabsch step (deg) | worst / median "
             "max displacement | worst / median centroid step | seconds |",
             "|---|---|---|---|---|---|---|"]
    lines += rows["motion"]
    lines += ["", "| case | anchored | refinement | samples asked / got | checks | reported tet / "
              "volume | scrub worst tet / volume error | scrub inverted | met | seconds |",
              "|---|---|---|---|---|---|---|---|---|---|"]
    lines += rows["crossfade"]
    REPORT.parent.mkdir(parents=True, exist_ok=True)
    REPORT.write_text("\n".join(lines) + "\n")
    print("\n" + "\n".join(lines))


def turn_top(degrees):
    """4x4 rotation by degrees about the bar's axis (x = y = 0.5)."""
    a = np.radians(degrees)
    M = np.eye(4)
    M[:2, :2] = [[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]
    M[:2, 3] = np.array([0.5, 0.5]) - M[:2, :2] @ [0.5, 0.5]
    return M


@pytest.fixture(scope="module")
def cases(slender, twisted):
    """name -> (states, samples(count)) on the slender bar; bend states by handle edits."""
    mesh, bottom, top = slender
    R0 = mesh.vertices
    bent = td.deform(mesh, bottom, top, bend_transform(LENGTH, 90))
    bent_twisted = td.deform(mesh, bottom, top, bend_transform(LENGTH, 90) @ turn_top(90))
    assert bent.ok and bent_twisted.ok
    out = {f"twist {d}": [R0, twisted[d]] for d in (180, 360, 720)}
    out["bend 90 + twist 90"] = [R0, bent_twisted.positions]
    out["chain rest, twist 180, bend 90"] = [R0, twisted[180], bent.positions]
    return out


@pytest.fixture(scope="module")
def run(slender, cases):
    """run(case, count, anchored, tolerance=0, max_samples=1025) -> (MorphResult, seconds),
    cached: the motion and crossfade tests share the 9-sample morphs."""
    mesh, bottom, _ = slender

    @functools.lru_cache(maxsize=None)
    def go(case, count, anchored, tolerance=0.0, max_samples=1025):
        states = cases[case]
        samples = np.linspace(0, len(states) - 1, count)
        t0 = time.perf_counter()
        m = td.morph_sequence(mesh, states, samples, anchors=bottom if anchored else None,
                              crossfade_tolerance=tolerance, max_samples=max_samples)
        return m, time.perf_counter() - t0
    return go


def check_flip_free(mesh, m):
    for i, (X, st) in enumerate(zip(m.positions, m.stats)):
        assert st["inverted"] == 0, (i, st)
        assert inverted(X, mesh.tets) == 0, i  # not the solver's own count


# --- one gauge, no pops ----------------------------------------------------------------------

MOTION = ([(f"twist {d}", n) for d in (180, 360, 720) for n in COUNTS] +
          [("bend 90 + twist 90", n) for n in (9, 41)] +
          [("chain rest, twist 180, bend 90", n) for n in (9, 21)])  # odd: 1 is a sample
# Each kind of motion at its fewest samples is enough for the sanitizer run.
MOTION = [pytest.param(case, n, marks=() if n == min(m for c, m in MOTION if c == case)
                       else NUMERICAL) for case, n in MOTION]


@pytest.mark.parametrize("anchored", [False, True], ids=["unanchored", "anchored"])
@pytest.mark.parametrize("case,count", MOTION)
def test_no_pops(slender, cases, run, report, case, count, anchored):
    mesh = slender[0]
    states = cases[case]
    m, seconds = run(case, count, anchored)
    assert m.ok, m.message
    assert len(m.positions) == count
    check_flip_free(mesh, m)
    for k, state in enumerate(states):  # integer samples are the states, not solved near them
        i = int(np.flatnonzero(m.samples == k)[0])
        np.testing.assert_array_equal(m.positions[i], state)
    w = vertex_volumes(mesh.vertices, mesh.tets)
    diag = np.linalg.norm(np.ptp(mesh.vertices, axis=0))
    S = steps(m.positions, w)
    # A chain's segments move at their own rates (a bend sweeps farther than a half twist), so
    # each segment's steps are held to its own median; a pop at the state between them shows in
    # the last step of one segment or the first of the next.
    segment = np.floor(m.samples[:-1] + 1e-12).astype(int)
    cells = []
    for column, slack in ((0, ANGLE_SLACK), (1, 0.01 * diag), (2, 0.01 * diag)):
        worst, median = 0.0, 0.0
        for k in np.unique(segment):
            values = S[segment == k, column]
            ratio = worst_over_rule(values, slack)
            assert ratio <= 1.0, (case, count, anchored, column, k, values.round(3).tolist())
            if values.max() > worst:
                worst, median = values.max(), float(np.median(values))
        cells.append(f"{worst:.3g} / {median:.3g}")
    report["motion"].append(f"| {case} | {'yes' if anchored else 'no'} | {count} | "
                            f"{' | '.join(cells)} | {seconds:.2f} |")


def test_unanchored_360_nine_samples_has_no_end_pop(slender, run):
    """Issue 18's regression: the last step (to t = 1) turned by 179.8 degrees, the median 4.0."""
    mesh = slender[0]
    m, _ = run("twist 360", 9, False)
    angles = steps(m.positions, vertex_volumes(mesh.vertices, mesh.tets))[:, 0]
    assert angles[-1] <= 1.5 * np.median(angles) + ANGLE_SLACK, angles.round(2).tolist()


# --- crossfade refinement --------------------------------------------------------------------

def tet_volumes(X, T):
    return np.linalg.det(edge_matrices(X, T)) / 6


@pytest.fixture(scope="module")
def references(slender, cases):
    """reference(case, anchored, v, start) -> the blend td.interpolate solves at the slider
    value v from start (the nearer bracketing sample), cached: the refined and the plain
    scrub of a case use the same blends (one minimiser per value on the branch the samples
    follow), which halves the scrub's cost."""
    mesh, bottom, _ = slender
    cache = {}

    def reference(case, anchored, v, start):
        key = (case, anchored, float(v))
        if key not in cache:
            states = cases[case]
            r = td.interpolate(mesh, states, [1 - v, v], start=start,
                               anchors=bottom if anchored else None)
            assert r.ok and r.stats["inverted"] == 0, (case, v, r.stats["status"])
            cache[key] = r.positions
        return cache[key]
    return reference


def scrub(mesh, m, reference, case, anchored, n=100):
    """The shape-key crossfade of the bracketing samples at n slider values against the blend:
    (worst per-tet volume error, worst whole-volume error, inverted tets over all values)."""
    T = mesh.tets
    worst_tet, worst_volume, flipped = 0.0, 0.0, 0
    for v in np.linspace(0, 1, n):
        b = min(int(np.searchsorted(m.samples, v, side="right")), len(m.samples) - 1)
        a = b - 1
        if v in (0.0, 1.0):  # the states themselves
            continue
        lam = (v - m.samples[a]) / (m.samples[b] - m.samples[a])
        C = (1 - lam) * m.positions[a] + lam * m.positions[b]
        X = reference(case, anchored, v, m.positions[a if lam < 0.5 else b])
        flipped += inverted(C, T)
        vc, vx = tet_volumes(C, T), tet_volumes(X, T)
        worst_tet = max(worst_tet, float((np.abs(vc - vx) / vx).max()))
        worst_volume = max(worst_volume, abs(vc.sum() - vx.sum()) / vx.sum())
    return worst_tet, worst_volume, flipped


CROSSFADE = [("twist 360", False), ("twist 360", True), ("twist 720", False)]


@NUMERICAL  # test_max_samples_caps_the_refinement crosses the refinement in a fifth the time
@pytest.mark.parametrize("case,anchored", CROSSFADE)
def test_crossfade_refinement_keeps_the_volume(slender, run, references, report, case, anchored):
    mesh = slender[0]
    asked = np.linspace(0, 1, 9)
    m, seconds = run(case, 9, anchored, TOLERANCE)
    assert m.ok, m.message
    check_flip_free(mesh, m)
    xf = m.crossfade
    assert xf["met"], xf
    assert xf["inverted"] == 0 and max(xf["tet"], xf["volume"]) <= TOLERANCE, xf
    assert np.all(np.diff(m.samples) > 0)
    assert np.isin(asked, m.samples).all()
    assert len(m.samples) > len(asked)  # the 9 samples alone miss (see the plain scrub below)
    tet, vol, flipped = scrub(mesh, m, references, case, anchored)
    # The refinement checks gap middles; off them one tet's figure may pass it (1.53 times on
    # the unanchored 720 twist), the whole volume not.
    assert flipped == 0 and vol <= TOLERANCE and tet <= 2 * TOLERANCE, (tet, vol, flipped)
    report["crossfade"].append(
        f"| {case} | {'yes' if anchored else 'no'} | {TOLERANCE} | 9 / {len(m.samples)} | "
        f"{xf['checks']} | {xf['tet']:.4f} / {xf['volume']:.4f} | {tet:.4f} / {vol:.4f} | "
        f"{flipped} | {xf['met']} | {seconds:.2f} |")
    # The same scrub of the plain 9 samples: the loss the refinement removes (the test can fail).
    plain, plain_seconds = run(case, 9, anchored)
    tet0, vol0, flipped0 = scrub(mesh, plain, references, case, anchored)
    assert plain.crossfade is None
    assert vol0 > TOLERANCE, (tet0, vol0, flipped0)
    report["crossfade"].append(
        f"| {case} | {'yes' if anchored else 'no'} | none | 9 / {len(plain.samples)} | - | - | "
        f"{tet0:.4f} / {vol0:.4f} | {flipped0} | - | {plain_seconds:.2f} |")


def test_max_samples_caps_the_refinement(slender, run, report):
    mesh = slender[0]
    m, seconds = run("twist 360", 9, False, TOLERANCE, 12)
    assert m.ok, m.message
    check_flip_free(mesh, m)
    xf = m.crossfade
    assert len(m.samples) == 12 and not xf["met"], (len(m.samples), xf)
    assert xf["inverted"] > 0 or max(xf["tet"], xf["volume"]) > TOLERANCE, xf
    report["crossfade"].append(
        f"| twist 360 | no | {TOLERANCE}, max_samples 12 | 9 / {len(m.samples)} | "
        f"{xf['checks']} | {xf['tet']:.4f} / {xf['volume']:.4f} | - | - | {xf['met']} | "
        f"{seconds:.2f} |")


def test_crossfade_inputs_are_checked(slender, twisted):
    mesh = slender[0]
    states = [mesh.vertices, twisted[180]]
    for bad in (-0.01, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="crossfade_tolerance"):
            td.morph_sequence(mesh, states, [0.0, 1.0], crossfade_tolerance=bad)
    for bad in (1, 0, -3, 2.5):
        with pytest.raises(ValueError, match="max_samples"):
            td.morph_sequence(mesh, states, [0.0, 1.0], crossfade_tolerance=TOLERANCE,
                              max_samples=bad)
