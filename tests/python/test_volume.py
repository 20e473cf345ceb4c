"""The volume term (volume_stiffness) and per-tet scale targets (tet_scale, region_scale) of the
plain-Python API; the paper's Fig. 5: a region of the bar grown isotropically and along one axis."""
import numpy as np
import pytest

import tetdeform as td


@pytest.fixture(scope="module")
def bar4():
    """The 1 x 1 x 4 bar of 4 x 4 x 16 cubes of the native bar edits, with its ends."""
    mesh = td.bar((4, 4, 16), (1.0, 1.0, 4.0))
    z = mesh.vertices[:, 2]
    return mesh, np.flatnonzero(z < 1e-9), np.flatnonzero(z > 4.0 - 1e-9)


def tet_volumes(mesh, X):
    e = X[mesh.tets[:, 1:]] - X[mesh.tets[:, :1]]
    return np.linalg.det(e) / 6.0


def middle_weights(mesh):
    """Weight 1 on the vertices with 1.5 <= z <= 2.5, 0 elsewhere."""
    z = mesh.vertices[:, 2]
    return ((z >= 1.5 - 1e-9) & (z <= 2.5 + 1e-9)).astype(float)


@pytest.mark.parametrize("scale", [1.5, (1.5, 1.0, 1.0)])
def test_region_grows_by_its_target(bar4, scale):
    """Fig. 5: the middle quarter of the bar grown by 1.5 (det U 3.375) and by (1.5, 1, 1), the
    bottom anchored and no handle. The region is the tets of weight 1, the rest those of weight 0
    (the one cell layer between them on each side, of fractional weight, is in neither). With the
    default volume stiffness: region 0.997 and 0.998 of det U, rest 1.001 (measured). Plain LSD
    misses both goals (region 0.83 / 0.89 of det U, rest 1.09 / 1.05): its bulk modulus is small
    next to its shear modulus, so the region's mismatch with its neighbours is paid in volume."""
    mesh, bottom, _ = bar4
    w = middle_weights(mesh)
    U = td.region_scale(mesh, w, scale)
    tet_w = w[mesh.tets].mean(axis=1)
    region, rest = tet_w == 1.0, tet_w == 0.0
    det_u = float(np.prod(np.broadcast_to(scale, (3,))))
    assert np.allclose(np.linalg.det(U[region]), det_u) and np.allclose(U[rest], np.eye(3))
    rest_volume = mesh.tet_volumes
    ratios = {}
    for kappa in (0.0, td.DEFAULT_VOLUME_STIFFNESS):
        result = td.deform(mesh, bottom, None, None, tet_scale=U, volume_stiffness=kappa)
        assert result.ok and result.stats["inverted"] == 0
        v = tet_volumes(mesh, result.positions)
        ratios[kappa] = (v[region].sum() / rest_volume[region].sum() / det_u,
                         v[rest].sum() / rest_volume[rest].sum())
        assert np.allclose(result.positions[bottom], mesh.vertices[bottom])
    region_ratio, rest_ratio = ratios[td.DEFAULT_VOLUME_STIFFNESS]
    assert abs(region_ratio - 1.0) < 0.05 and abs(rest_ratio - 1.0) < 0.02
    plain_region, plain_rest = ratios[0.0]
    assert abs(plain_region - 1.0) > abs(region_ratio - 1.0)
    assert abs(plain_rest - 1.0) > abs(rest_ratio - 1.0)


def test_anisotropic_region_grows_along_its_axis(bar4):
    """(1.5, 1, 1) in a frame turned 90 degrees about z grows the region along y, not x."""
    mesh, bottom, _ = bar4
    w = middle_weights(mesh)
    turn = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    result = td.deform(mesh, bottom, None, None, tet_scale=td.region_scale(mesh, w, (1.5, 1, 1),
                                                                           frame=turn),
                       volume_stiffness=td.DEFAULT_VOLUME_STIFFNESS)
    mid = np.abs(mesh.vertices[:, 2] - 2.0) < 1e-9
    extent = np.ptp(result.positions[mid], axis=0)
    assert result.ok and extent[1] > 1.3 and extent[0] < 1.1


def test_region_scale_interpolates_in_log_space(small_bar):
    mesh, _, _ = small_bar
    w = np.full(mesh.num_vertices, 0.5)
    U = td.region_scale(mesh, w, (4.0, 1.0, 0.25))
    assert U.shape == (mesh.num_tets, 3, 3) and U.flags.c_contiguous
    assert np.allclose(U, np.diag([2.0, 1.0, 0.5]))
    R = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    U = td.region_scale(mesh, np.ones(mesh.num_vertices), (2.0, 1.0, 1.0), frame=R)
    assert np.allclose(U, R @ np.diag([2.0, 1.0, 1.0]) @ R.T)
    # A tet's weight is the mean of its vertices' weights.
    w = np.zeros(mesh.num_vertices)
    w[mesh.tets[0, 0]] = 1.0
    assert np.isclose(np.linalg.det(td.region_scale(mesh, w, 2.0)[0]), 2.0 ** (3 * 0.25))


def test_region_scale_checks(small_bar):
    mesh, _, _ = small_bar
    ones = np.ones(mesh.num_vertices)
    with pytest.raises(ValueError, match="vertex_weights must have"):
        td.region_scale(mesh, ones[:-1], 1.5)
    with pytest.raises(ValueError, match=r"in \[0, 1\]"):
        td.region_scale(mesh, 2 * ones, 1.5)
    with pytest.raises(ValueError, match="scale must be"):
        td.region_scale(mesh, ones, (1.5, -1.0, 1.0))
    with pytest.raises(ValueError, match="rotation"):
        td.region_scale(mesh, ones, 1.5, frame=np.diag([1.0, 1.0, -1.0]))


def test_tet_scale_checks_name_the_tet(small_bar):
    mesh, bottom, top = small_bar
    U = np.tile(np.eye(3), (mesh.num_tets, 1, 1))
    with pytest.raises(ValueError, match=r"shape \(%d, 3, 3\)" % mesh.num_tets):
        td.Deformation(mesh, bottom, top, mesh.vertices[top], tet_scale=U[:-1])
    bad = U.copy()
    bad[7, 0, 0] = np.nan
    with pytest.raises(ValueError, match="tet 7 is not finite"):
        td.deform(mesh, bottom, top, mesh.vertices[top], tet_scale=bad)
    bad = U.copy()
    bad[5] = np.diag([1.0, 1.0, -1.0])
    with pytest.raises(ValueError, match="tet 5 has det -1"):
        td.Deformation(mesh, bottom, top, mesh.vertices[top], tet_scale=bad)
    with pytest.raises(ValueError, match="tet 5"):
        td.metrics(mesh, mesh.vertices, tet_scale=bad)
    with pytest.raises(ValueError, match="no handles"):
        td.deform(mesh, bottom, None, None)


def test_volume_stiffness_checks(small_bar):
    mesh, bottom, top = small_bar
    for bad in (-1.0, np.inf, "stiff"):
        with pytest.raises(ValueError, match="volume_stiffness must be"):
            td.Deformation(mesh, bottom, top, mesh.vertices[top], volume_stiffness=bad)
    with pytest.raises(ValueError, match="barrier metric"):
        td.deform(mesh, bottom, top, mesh.vertices[top], "arap", volume_stiffness=1.0)
    with pytest.raises(ValueError, match="volume_stiffness must be"):
        td.metrics(mesh, mesh.vertices, volume_stiffness=-2.0)
    assert td.Deformation(mesh, bottom, top, mesh.vertices[top], "arap").volume_stiffness == 0.0


def test_volume_stiffness_keeps_an_elongated_bar_volume(bar4):
    """The bar pulled 37.5% longer: 1.86x its volume with plain LSD, 1.018x with the default
    stiffness; the reported energies are those minimised."""
    mesh, bottom, top = bar4
    pull = np.eye(4)
    pull[2, 3] = 1.5
    plain = td.deform(mesh, bottom, top, pull)
    kept = td.deform(mesh, bottom, top, pull, volume_stiffness=td.DEFAULT_VOLUME_STIFFNESS)
    assert plain.ok and kept.ok and kept.stats["inverted"] == 0
    assert plain.stats["volume_ratio"] > 1.8
    assert abs(kept.stats["volume_ratio"] - 1.0) < 0.03
    q = td.metrics(mesh, kept.positions, volume_stiffness=td.DEFAULT_VOLUME_STIFFNESS)
    assert q["energy"] == pytest.approx(kept.stats["energy"], rel=1e-12)
    assert np.allclose(q["tet_energy"], kept.tet_energy)
    J = np.diag([1.0, 1.0, 2.0])
    assert td._native.energy_value("lsd", J, 3.0) == pytest.approx(
        td._native.energy_value("lsd", J) + 3.0 * np.log(2.0) ** 2)
