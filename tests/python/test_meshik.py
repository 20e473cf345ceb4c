"""MeshIK (Sumner et al. 2005), the deformation learning baseline, through the Python API: a bent
example reproduced from its handle, the linear variant, a part-way edit, and the input checks."""
import numpy as np
import pytest

import tetdeform as td
from conftest import bend_transform

LENGTH = 4.0


@pytest.fixture(scope="module")
def bent(small_bar):
    """The small bar, its bottom and top, and its LSD bends of 90 and 45 degrees."""
    mesh, bottom, top = small_bar
    poses = {}
    for degrees in (90, 45):
        r = td.deform(mesh, bottom, top, bend_transform(LENGTH, degrees))
        assert r.ok and r.stats["inverted"] == 0
        poses[degrees] = r.positions
    return mesh, bottom, top, poses


def edit(bent, examples, handle_pose, **options):
    """MeshIK with the bottom and top held where they are in handle_pose; checks it converged
    without inverting a tet."""
    mesh, bottom, top, poses = bent
    fixed = np.concatenate([bottom, top])
    r = td.meshik(mesh, [poses[k] for k in examples], fixed, poses[handle_pose][fixed], **options)
    assert r["status"] == "converged", r["message"]
    assert r["inverted"] == 0
    return r


def test_reproduces_the_example_from_its_handle(bent):
    mesh, _, _, poses = bent
    r = edit(bent, [90], 90)
    assert r["positions"].shape == (mesh.num_vertices, 3)
    assert np.abs(r["positions"] - poses[90]).max() < 1e-6
    assert r["weights"].shape == (2,)
    np.testing.assert_allclose(r["weights"], [0.0, 1.0], atol=1e-6)
    assert r["energy"] < 1e-12 and r["iterations"] >= 1


def test_part_way_edit_blends_rest_and_example(bent):
    r = edit(bent, [90], 45)
    assert ((r["weights"] > 0.2) & (r["weights"] < 0.8)).all(), r["weights"]
    linear = edit(bent, [90], 45, linear=True)
    assert linear["iterations"] == 1
    # The linear blend of gradients shrinks what it turns: a worse fit than the nonlinear one.
    assert linear["energy"] > r["energy"]


def test_without_the_rest_pose_one_weight_per_example(bent):
    r = edit(bent, [90, 45], 90, include_rest=False)
    assert r["weights"].shape == (2,)
    np.testing.assert_allclose(r["weights"], [1.0, 0.0], atol=1e-5)


def test_bad_input_raises_value_error(bent):
    mesh, bottom, top, poses = bent
    fixed = np.concatenate([bottom, top])
    good = poses[90][fixed]
    flat = mesh.vertices.copy()
    flat[:, 0] = 0.0
    with pytest.raises(ValueError, match="examples"):
        td.meshik(mesh, [], fixed, good)
    with pytest.raises(ValueError, match="rows"):
        td.meshik(mesh, [poses[90][:-1]], fixed, good)
    with pytest.raises(ValueError, match="flip-free"):
        td.meshik(mesh, [flat], fixed, good)
    with pytest.raises(ValueError, match="outside"):
        td.meshik(mesh, [poses[90]], [mesh.num_vertices], good[:1])
    with pytest.raises(ValueError, match="more than once"):
        td.meshik(mesh, [poses[90]], [0, 0], good[:2])
    with pytest.raises(ValueError, match="at least one"):
        td.meshik(mesh, [poses[90]], [], np.zeros((0, 3)))
    with pytest.raises(ValueError, match="fixed_positions"):
        td.meshik(mesh, [poses[90]], fixed, good[:-1])
    with pytest.raises(ValueError, match="max_iterations"):
        td.meshik(mesh, [poses[90]], fixed, good, max_iterations=0)
    with pytest.raises(ValueError, match="start_weights"):
        td.meshik(mesh, [poses[90]], fixed, good, start_weights=[1.0])
    with pytest.raises(ValueError, match="TetMesh"):
        td.meshik(mesh.vertices, [poses[90]], fixed, good)
