"""Deformation transfer (Sec. 5.3, Eq. 7, the paper's Fig. 7) on bars: compatible targets of
other thickness, an identical copy, and a differently tetrahedralized bar by overlap."""
import numpy as np
import pytest

import tetdeform as td
from conftest import bend_transform

LENGTH = 4.0


def twist_transform(degrees, width=1.0, length=LENGTH):
    a = np.radians(degrees)
    c, s = np.cos(a), np.sin(a)
    m = np.eye(4)
    m[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    centre = np.array([width / 2, width / 2, 0.0])
    m[:3, 3] = centre - m[:3, :3] @ centre
    return m


@pytest.fixture(scope="module")
def source():
    """The 1 x 1 x 4 bar bent 90 degrees and twisted 180, bottom anchored, top the handle."""
    mesh = td.bar((4, 4, 16), (1.0, 1.0, LENGTH))
    z = mesh.vertices[:, 2]
    bottom, top = np.flatnonzero(z < 1e-9), np.flatnonzero(z > LENGTH - 1e-9)
    edits = {}
    for name, transform in (("bend", bend_transform(LENGTH, 90)), ("twist", twist_transform(180))):
        result = td.deform(mesh, bottom, top, transform)
        assert result.ok and result.stats["inverted"] == 0
        edits[name] = result.positions
    return mesh, bottom, top, edits


def tip_turn(rest, deformed, top):
    """Degrees the top face turned: the rotation that best maps its rest points to deformed."""
    R = td.rigid_fit(rest[top], deformed[top])[:3, :3]
    return np.degrees(np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1)))


def base_motion(rest, deformed, base):
    """(how far the base's best rigid fit moved it, how far its farthest vertex moved): the
    first is where the base went, the difference its own change of shape."""
    fit = td.rigid_fit(rest[base], deformed[base])
    placed = rest[base] @ fit[:3, :3].T + fit[:3, 3]
    return (np.linalg.norm(placed - rest[base], axis=1).max(),
            np.linalg.norm(deformed[base] - rest[base], axis=1).max())


def pure_bend(V, degrees, length):
    """V (#V, 3) of a bar along z (axis x = y = 0.5) bent in the x-z plane as Blender's Simple
    Deform bends it: each cross-section turned rigidly by degrees * z / length, the base in
    place."""
    k = np.radians(degrees) / length
    u, phi = V[:, 0] - 0.5, k * V[:, 2]
    bent = V.copy()
    bent[:, 0] = 0.5 + 1 / k - (1 / k - u) * np.cos(phi)
    bent[:, 2] = (1 / k - u) * np.sin(phi)
    return bent


def twist_turn(rest, deformed):
    """Degrees the top turned about the bar's axis, unwrapped level by level from the bottom
    (a rotation angle alone cannot tell 200 degrees from 160)."""
    levels = np.unique(np.round(rest[:, 2], 9))
    angles = []
    for z in levels:
        ring = np.flatnonzero(np.abs(rest[:, 2] - z) < 1e-9)
        if len(ring) < 4:  # a TetGen interior vertex alone at its height
            continue
        P = rest[ring, :2] - rest[ring, :2].mean(axis=0)
        Q = deformed[ring, :2] - deformed[ring, :2].mean(axis=0)
        cross = P[:, 0] * Q[:, 1] - P[:, 1] * Q[:, 0]  # numpy 2 deprecates np.cross in 2-D
        angles.append(np.arctan2(cross.sum(), (P * Q).sum()))
    return np.degrees(np.unwrap(angles)[-1])


def scaled_bar(mesh, thickness):
    """The same tets with the cross-section scaled about the axis (a compatible target)."""
    V = mesh.vertices.copy()
    V[:, :2] = 0.5 + thickness * (V[:, :2] - 0.5)
    return td.TetMesh(V, mesh.tets)


def turn(edit, rest, deformed, top):
    return tip_turn(rest, deformed, top) if edit == "bend" else twist_turn(rest, deformed)


@pytest.mark.parametrize("edit", ["bend", "twist"])
def test_thicker_turns_less_thinner_more(source, edit):
    mesh, bottom, top, edits = source
    turns = {}
    for thickness in (0.67, 1.0, 1.5):
        target = scaled_bar(mesh, thickness)
        result = td.transfer(mesh, edits[edit], target, anchors=bottom)
        assert result.ok and result.stats["inverted"] == 0
        turns[thickness] = turn(edit, target.vertices, result.positions, top)
    print(edit, {k: round(v, 2) for k, v in turns.items()},
          "source", round(turn(edit, mesh.vertices, edits[edit], top), 2))
    assert turns[1.5] < turns[1.0] < turns[0.67]


def test_identical_copy_reproduces_the_source(source):
    mesh, bottom, _top, edits = source
    copy = td.TetMesh(mesh.vertices, mesh.tets)
    for edit in ("bend", "twist"):
        with_anchors = td.transfer(mesh, edits[edit], copy, anchors=bottom)
        assert np.abs(with_anchors.positions - edits[edit]).max() < 1e-6
        free = td.transfer(mesh, edits[edit], copy)  # no anchors: moved as the source moved
        assert free.stats["inverted"] == 0
        assert np.abs(free.positions - edits[edit]).max() < 1e-5


def test_overlap_with_other_tets(source):
    mesh, _bottom, top, edits = source
    faces = td.boundary_faces(mesh.tets)
    used = np.unique(faces)
    remap = np.zeros(mesh.num_vertices, dtype=np.int32)
    remap[used] = np.arange(len(used))
    other = td.tetrahedralize(mesh.vertices[used], remap[faces], max_volume=0.004)
    assert other.num_tets != mesh.num_tets
    z = other.vertices[:, 2]
    bottom, other_top = np.flatnonzero(z < 1e-9), np.flatnonzero(z > LENGTH - 1e-9)
    for edit in ("bend", "twist"):
        result = td.transfer(mesh, edits[edit], other, anchors=bottom,
                             correspondence="overlap")
        assert result.ok and result.stats["inverted"] == 0 and result.stats["unmatched"] == 0
        source_turn = turn(edit, mesh.vertices, edits[edit], top)
        other_turn = turn(edit, other.vertices, result.positions, other_top)
        print(edit, "overlap tip turn", round(other_turn, 2), "source", round(source_turn, 2))
        assert abs(other_turn - source_turn) < 0.01 * source_turn


def test_unanchored_target_stays_where_the_source_does(bar):
    """Issue 19: a bend whose base stays, given without anchors to a bar twice as thick. The
    gradients fix the target up to a rigid motion; it is taken from where the source carries
    the target (not the source's own best fit, which moved the base by 0.094 of the length) and
    holds what the source leaves in place. The thick bar bends about half as far, as anchored."""
    mesh, bottom, top = bar
    length = mesh.vertices[:, 2].max()
    bent = pure_bend(mesh.vertices, 90, length)
    target = scaled_bar(mesh, 2.0)
    free = td.transfer(mesh, bent, target)
    anchored = td.transfer(mesh, bent, target, anchors=bottom)
    assert free.ok and free.stats["inverted"] == 0
    placement, farthest = base_motion(target.vertices, free.positions, bottom)
    turns = [tip_turn(target.vertices, r.positions, top) for r in (free, anchored)]
    print(f"base placed within {placement / length:.2e} L, farthest vertex "
          f"{farthest / length:.2e} L; tip turn {turns[0]:.2f}, anchored {turns[1]:.2f}")
    assert placement < 1e-3 * length
    assert farthest < 5e-3 * length  # the base's own warp: nothing holds it flat
    assert abs(turns[0] - turns[1]) < 1.0


@pytest.mark.parametrize("thickness", [0.5, 2.0])
def test_unanchored_overlap_stays_where_the_source_does(bar, thickness):
    """A target over the source's lower half (a sleeve: inside it, or around it and
    extrapolated) follows the source's map there, base in place; the source's best rigid fit
    (the whole bar's bend) moved it by 0.10 and 0.13 of the length."""
    mesh, _bottom, _top = bar
    length = mesh.vertices[:, 2].max()
    bent = pure_bend(mesh.vertices, 90, length)
    sleeve = td.bar((4, 4, 12), (thickness, thickness, length / 2))
    sleeve = td.TetMesh(sleeve.vertices + [0.5 - thickness / 2, 0.5 - thickness / 2, 0],
                        sleeve.tets)
    base = np.flatnonzero(sleeve.vertices[:, 2] < 1e-9)
    result = td.transfer(mesh, bent, sleeve, correspondence="overlap")
    assert result.ok and result.stats["inverted"] == 0
    assert (result.stats["unmatched"] > 0) == (thickness > 1)
    _placement, farthest = base_motion(sleeve.vertices, result.positions, base)
    error = np.abs(result.positions - pure_bend(sleeve.vertices, 90, length)).max()
    print(f"sleeve {thickness}: base moved {farthest / length:.2e} L; off the bend by "
          f"{error / length:.2e} L")
    # Outside the source its map is extrapolated to first order from the nearest tet, off by
    # about curvature x tet size x distance outside (5.5e-3 L at the sleeve's base corners).
    bound = 1e-2 if thickness > 1 else 1e-3
    assert farthest < bound * length and error < bound * length


def test_rigid_fit():
    """A rigid motion is recovered from the points it moved, whatever their weights."""
    rng = np.random.default_rng(3)
    P = rng.normal(size=(20, 3))
    Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    R = Q * np.sign(np.linalg.det(Q))
    t = np.array([0.5, -2.0, 3.0])
    for weights in (None, rng.uniform(0.1, 2.0, 20)):
        fit = td.rigid_fit(P, P @ R.T + t, weights)
        assert np.abs(fit[:3, :3] - R).max() < 1e-12 and np.abs(fit[:3, 3] - t).max() < 1e-12
    with pytest.raises(ValueError, match="weights"):
        td.rigid_fit(P, P, np.ones(19))
    with pytest.raises(ValueError, match="at least one"):
        td.rigid_fit(np.zeros((0, 3)), np.zeros((0, 3)))


def test_errors(source):
    mesh, bottom, _top, edits = source
    other = td.bar((2, 2, 8), (1.0, 1.0, LENGTH))
    with pytest.raises(ValueError, match="same tets"):
        td.transfer(mesh, edits["bend"], other)
    with pytest.raises(ValueError, match="correspondence"):
        td.transfer(mesh, edits["bend"], mesh, correspondence="nearest")
    flipped = edits["bend"].copy()
    flipped[:, 0] *= -1
    with pytest.raises(ValueError, match="inverted"):
        td.transfer(mesh, flipped, mesh, anchors=bottom)
