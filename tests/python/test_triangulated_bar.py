"""Issue 18: a triangulated 1 x 1 x 7 bar (a 4 x 4 x 28 grid of quads split into triangles, as
bmesh.ops.triangulate leaves a bisected cube) made into tets by td.tetrahedralize and bound by
td.compatible_state to its surface twisted 180, 360 and 720 degrees: flip-free, the surface
exact. Without interior vertices (quality=0: TetGen adds no point at all) the twist is refused
up front, naming tets that have all four vertices on the surface."""
import numpy as np
import pytest

import tetdeform as td

LENGTH = 7.0


def triangulated_bar():
    """(V (482, 3), F (960, 3)): the boundary of a 4 x 4 x 28-cube tet bar, its vertices
    renumbered to the surface's own."""
    grid = td.bar((4, 4, 28), (1.0, 1.0, LENGTH))
    F = td.boundary_faces(grid.tets)
    used, F = np.unique(F, return_inverse=True)
    return grid.vertices[used], F.reshape(-1, 3).astype(np.int32)


def twist(X, degrees):
    """Turn about the bar's axis proportional to height (Blender's Simple Deform twist)."""
    a = np.radians(degrees) * X[:, 2] / LENGTH
    x, y = X[:, 0] - 0.5, X[:, 1] - 0.5
    return np.c_[0.5 + np.cos(a) * x - np.sin(a) * y, 0.5 + np.sin(a) * x + np.cos(a) * y,
                 X[:, 2]]


@pytest.fixture(scope="module")
def surface():
    return triangulated_bar()


@pytest.fixture(scope="module")
def mesh(surface):
    return td.tetrahedralize(*surface)


def test_the_surface_is_kept_first_and_interior_vertices_are_added(surface, mesh):
    V, _F = surface
    assert len(V) == 482 and mesh.num_surface_vertices == 482
    np.testing.assert_array_equal(mesh.vertices[:482], V)
    assert mesh.num_vertices - 482 > 40  # TetGen alone leaves about a dozen
    assert mesh.flipped_count == 0


@pytest.mark.parametrize("degrees", [180, 360, 720])
def test_twisted_bar_binds_flip_free(surface, mesh, degrees):
    V, _F = surface
    targets = twist(V, degrees)
    state = td.compatible_state(mesh, targets)
    assert state.stats["inverted"] == 0 and state.stats["min_det"] > 0
    assert state.stats["untangle_stop"] == "positive"
    assert td.metrics(mesh, state.positions)["inverted"] == 0
    np.testing.assert_array_equal(state.positions[:482], targets)


def test_tets_of_surface_vertices_only_are_named_and_refused_up_front(surface):
    V, F = surface
    bare = td.tetrahedralize(V, F, quality=0)  # no interior vertex at all
    with pytest.raises(ValueError, match=r"stay inverted \(first: tet \d+ with vertices .*all "
                                         r"four vertices of each are on the surface") as caught:
        td.compatible_state(bare, twist(V, 720))
    held = caught.value.held_tets
    assert len(held) > 0 and (bare.tets[held] < 482).all()
    assert "interior vertices" in str(caught.value)


def test_untangler_caps_are_checked(mesh, surface):
    with pytest.raises(ValueError, match="max_outer must be an integer >= 1"):
        td.compatible_state(mesh, surface[0], max_outer=0)


def test_a_mirrored_target_is_refused_as_inside_out(surface, mesh):
    V, _F = surface
    with pytest.raises(ValueError) as caught:
        td.compatible_state(mesh, V * [-1.0, 1.0, 1.0])
    assert caught.value.target_problem == "inside out"
    assert str(caught.value) == (
        "compatible_state: no flip-free interior found for the target: the target surface is "
        "inside out (mirrored): it encloses a volume of -7 where the rest shape encloses 7")


def test_a_self_intersecting_target_is_named_with_where(surface, mesh):
    V, _F = surface
    folded = V.copy()
    top = folded[:, 2] > 5.0
    folded[top, 2] -= 4.0  # the top 2 units pushed down into the bar
    with pytest.raises(ValueError) as caught:
        td.compatible_state(mesh, folded)
    message = str(caught.value)
    assert caught.value.target_problem == "self-intersecting"
    assert message.startswith("compatible_state: no flip-free interior found for the target: the "
                              "target surface intersects itself: ")
    assert "pairs of its faces meet, first the triangles through vertices" in message
    assert "?" not in message
