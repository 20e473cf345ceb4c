"""api.deform with examples (deformation learning, Eq. 9): the weights come back, the example
is reproduced where the handle asks for it, extrapolation past it, learning from another
compatible source, and the input checks."""
import numpy as np
import pytest

import tetdeform as td


def twist(X, degrees, length=4.0):
    a = np.radians(degrees) * X[:, 2] / length
    c, s = np.cos(a), np.sin(a)
    x, y = X[:, 0] - 0.5, X[:, 1] - 0.5
    out = X.copy()
    out[:, 0], out[:, 1] = 0.5 + c * x - s * y, 0.5 + s * x + c * y
    return out


def turn_top(degrees):
    a = np.radians(degrees)
    T = np.eye(4)
    T[:2, :2] = [[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]
    T[:2, 3] = 0.5 - T[:2, :2] @ [0.5, 0.5]
    return T


@pytest.fixture(scope="module")
def bar():
    mesh = td.bar((3, 3, 12))
    V = mesh.vertices
    return mesh, np.where(V[:, 2] < 1e-9)[0], np.where(V[:, 2] > 4 - 1e-9)[0]


def test_example_reproduced_and_extrapolated(bar):
    mesh, bottom, top = bar
    example = twist(mesh.vertices, 90)
    r = td.deform(mesh, bottom, top, turn_top(90), examples=[example])
    assert r.ok and r.stats["inverted"] == 0
    assert np.abs(r.positions - example).max() < 1e-6
    np.testing.assert_allclose(r.weights, [0.0, 1.0], atol=1e-6)
    assert r.stats["weights"] == pytest.approx([0.0, 1.0], abs=1e-6)
    far = td.deform(mesh, bottom, top, turn_top(150), examples=[example])
    assert far.ok and far.stats["inverted"] == 0
    assert far.weights[1] > 1.4  # past the example: the weights extrapolate
    plain = td.deform(mesh, bottom, top, turn_top(90))
    assert plain.weights is None and "weights" not in plain.stats


def test_learning_from_another_compatible_source(bar):
    mesh, bottom, top = bar
    # The source is the bar made twice as thick about its axis: the same tets, other rest.
    source_rest = mesh.vertices.copy()
    source_rest[:, :2] = 0.5 + 2.0 * (source_rest[:, :2] - 0.5)
    example = twist(source_rest, 90)
    r = td.deform(mesh, bottom, top, turn_top(90), examples=[example], example_rest=source_rest)
    assert r.ok and r.stats["inverted"] == 0
    # A twist's stretch does not depend on the thickness the same way: the weight is near 1
    # but the thin bar's shape is its own.
    assert 0.5 < r.weights[1] < 1.5


def test_without_the_rest_pose(bar):
    mesh, bottom, top = bar
    examples = [twist(mesh.vertices, 90), twist(mesh.vertices, -90)]
    r = td.deform(mesh, bottom, top, turn_top(45), examples=examples, include_rest=False)
    assert r.ok and len(r.weights) == 2 and r.stats["inverted"] == 0


def test_bad_examples(bar):
    mesh, bottom, top = bar
    V = mesh.vertices
    with pytest.raises(ValueError, match="rest pose itself"):
        td.deform(mesh, bottom, top, turn_top(30), examples=[V])
    with pytest.raises(ValueError, match="same pose"):
        td.deform(mesh, bottom, top, turn_top(30), examples=[twist(V, 30), twist(V, 30)])
    with pytest.raises(ValueError, match="example 0"):
        td.deform(mesh, bottom, top, turn_top(30), examples=[V[:-1]])
    with pytest.raises(ValueError, match="non-empty list"):
        td.deform(mesh, bottom, top, turn_top(30), examples=[])
    flipped = V.copy()
    flipped[:, 0] = 1.0 - flipped[:, 0]  # a mirror: every tet inverted
    with pytest.raises(ValueError, match="inverted"):
        td.deform(mesh, bottom, top, turn_top(30), examples=[flipped])
