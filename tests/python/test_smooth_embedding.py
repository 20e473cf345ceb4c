"""The smooth embedding (issue 27): a surface carried through a coarse Voxel Cage bends without
creases along the cage's tets, its handles and anchors met where it is shown, the cage flip-free;
and every way of showing a cage solve (deform, Session, fit_cage for morphs) shows it so."""
import numpy as np
import pytest

import tetdeform as td
from surface_figures import arm, arm_bend, arm_constraints, crease_figure, enclosed_volume


@pytest.fixture(scope="module")
def arm_in_cage():
    V, F = arm()
    anchors, handle = arm_constraints(V)
    return V, F, anchors, handle, td.cage(V, F)  # the default Resolution


def _solve(scene, smoothness):
    V, F, anchors, handle, cage = scene
    embedding = td.embed(cage, V, smoothness=smoothness)
    result = td.deform(cage, anchors, [handle], [arm_bend()], embedding=embedding,
                       volume_stiffness=td.DEFAULT_VOLUME_STIFFNESS)
    assert result.ok and result.stats["inverted"] == 0
    constrained = np.concatenate([anchors, handle])
    figure = crease_figure(V, result.points, F, constrained, embedding.tet,
                           np.unique(embedding.tet[constrained]))
    return result, figure


def test_the_default_cage_bends_the_arm_without_creases(arm_in_cage):
    V, F, anchors, handle, _cage = arm_in_cage
    linear, (linear_ratio, linear_across, _) = _solve(arm_in_cage, 0.0)
    smooth, (ratio, across, _inside) = _solve(arm_in_cage, td.DEFAULT_SMOOTHNESS)
    assert linear_ratio > 6.0  # the creases along the cage's tets of the linear embedding
    assert ratio <= 2.0, ratio
    assert across < 0.5 * linear_across
    # Met on the surface that is shown: the handle by its transform, the anchors where they are.
    moved = np.c_[V[handle], np.ones(len(handle))] @ arm_bend().T
    assert np.abs(smooth.points[handle] - moved[:, :3]).max() <= 1e-6
    assert np.abs(smooth.points[anchors] - V[anchors]).max() <= 1e-6
    # The same cage deformation, shown another way.
    assert np.abs(smooth.positions - linear.positions).max() <= 1e-9
    assert abs(enclosed_volume(smooth.points, F) / enclosed_volume(V, F) - 1) < 0.01


def test_a_session_shows_what_deform_shows(arm_in_cage):
    V, _F, anchors, handle, cage = arm_in_cage
    embedding = td.embed(cage, V)
    session = td.Session(td.Deformation(cage, anchors, [handle], [np.eye(4)],
                                        embedding=embedding,
                                        volume_stiffness=td.DEFAULT_VOLUME_STIFFNESS))
    session.update([arm_bend(45.0, 30.0)], seconds=30.0)
    for _ in range(200):
        if session.done:
            break
        session.step(0.05)
    fresh = td.deform(cage, anchors, [handle], [arm_bend(45.0, 30.0)], embedding=embedding,
                      volume_stiffness=td.DEFAULT_VOLUME_STIFFNESS)
    shown = session.points()
    assert np.abs(shown - fresh.points).max() <= 1e-5
    assert np.abs(shown - embedding.apply(session.positions)).max() > 1e-3  # not linear
    moved = np.c_[V[handle], np.ones(len(handle))] @ arm_bend(45.0, 30.0).T
    assert np.abs(shown[handle] - moved[:, :3]).max() <= 1e-6


def test_a_fitted_cage_meets_its_shape_where_it_is_shown(arm_in_cage):
    """A morph's states under a cage: the fit's residual is against the shown surface, so the
    state plus its residual is the shape itself, exactly."""
    V, _F, anchors, _handle, cage = arm_in_cage
    shape = V.copy()
    shape[:, 0] += 0.1 * np.sin(V[:, 2])  # a gentle S along the arm
    embedding = td.embed(cage, V)
    shown = embedding.smoothed(cage, np.unique(embedding.vertices[anchors]))
    fit = td.fit_cage(cage, shown, shape)
    assert fit.stats["inverted"] == 0
    assert np.abs(shown.apply(fit.positions) + fit.residual - shape).max() <= 1e-12
    assert fit.stats["residual"] < 0.01


def test_smoothness_is_checked_and_zero_is_the_linear_embedding(arm_in_cage):
    V, _F, _anchors, _handle, cage = arm_in_cage
    with pytest.raises(ValueError, match="smoothness must be between 0 and 1"):
        td.embed(cage, V, smoothness=1.5)
    linear = td.embed(cage, V, smoothness=0.0)
    assert linear.smoothed(cage, []) is linear
    with pytest.raises(ValueError, match="the TetMesh this embedding was made in"):
        td.embed(cage, V).smoothed(td.bar(), [])
    X = cage.vertices * 1.1
    assert np.array_equal(linear.apply(X), td.embed(cage, V).apply(X))  # not smoothed: linear
