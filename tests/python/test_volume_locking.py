"""Issue 27, item 2: the volume term does not lock. The arm of surface_figures bound as a Mesh
(TetGen at the add-on's defaults), its upper 30% bent 90 degrees and twisted 90: at the default
Volume Stiffness its surface is as smooth as Pure LSD's (the dent figure, p99 of the dihedral
change, within 1.5x) while its volume stays within 1%, flip-free, the handle met. Measured: dent
5.66 degrees against Pure LSD's 5.15 (33.2 with the former per-tet term), volume 0.9994 (Pure
LSD 0.957). The same arm through its voxel cage keeps the term working there."""
import numpy as np
import pytest

import tetdeform as td
from surface_figures import arm, arm_bend, arm_constraints, dent_figure


@pytest.fixture(scope="module")
def arm_scene():
    V, F = arm()
    anchors, handle = arm_constraints(V)
    return V, F, anchors, handle


def handle_error(result, V, handle):
    target = V[handle] @ arm_bend()[:3, :3].T + arm_bend()[:3, 3]
    return np.abs(result.points[handle] - target).max()


@pytest.fixture(scope="module")
def mesh_bind(arm_scene):
    V, F, anchors, handle = arm_scene
    mesh = td.tetrahedralize(V, F)
    return {kappa: td.deform(mesh, anchors, [handle], [arm_bend()], volume_stiffness=kappa)
            for kappa in (0.0, td.DEFAULT_VOLUME_STIFFNESS)}


def test_default_volume_term_keeps_the_mesh_bind_smooth(arm_scene, mesh_bind):
    V, F, anchors, handle = arm_scene
    constrained = np.concatenate([anchors, handle])
    dents = {}
    for kappa, result in mesh_bind.items():
        assert result.ok and result.stats["status"] == "converged"
        assert result.stats["inverted"] == 0
        assert handle_error(result, V, handle) < 1e-6
        assert np.array_equal(result.points[anchors], V[anchors])
        dents[kappa] = dent_figure(V, result.points, F, constrained)
    default = mesh_bind[td.DEFAULT_VOLUME_STIFFNESS]
    print(f"dent p99: default {dents[td.DEFAULT_VOLUME_STIFFNESS]:.2f}, Pure LSD {dents[0.0]:.2f}; "
          f"volume {default.stats['volume_ratio']:.4f}, Pure LSD "
          f"{mesh_bind[0.0].stats['volume_ratio']:.4f}")
    assert dents[td.DEFAULT_VOLUME_STIFFNESS] <= 1.5 * dents[0.0]
    assert abs(default.stats["volume_ratio"] - 1.0) < 0.01
    # Pure LSD loses more than 4% here: the term is what keeps the volume.
    assert mesh_bind[0.0].stats["volume_ratio"] < 0.97


def test_default_volume_term_works_through_a_cage(arm_scene):
    V, F, anchors, handle = arm_scene
    cage = td.cage(V, F)
    embedding = td.embed(cage, V)
    plain, kept = (td.deform(cage, anchors, [handle], [arm_bend()], embedding=embedding,
                             volume_stiffness=kappa)
                   for kappa in (0.0, td.DEFAULT_VOLUME_STIFFNESS))
    for result in (plain, kept):
        assert result.ok and result.stats["inverted"] == 0
        assert handle_error(result, V, handle) < 1e-6
    print(f"cage volume: default {kept.stats['volume_ratio']:.4f}, Pure LSD "
          f"{plain.stats['volume_ratio']:.4f}")
    assert abs(kept.stats["volume_ratio"] - 1.0) < abs(plain.stats["volume_ratio"] - 1.0)
    assert abs(kept.stats["volume_ratio"] - 1.0) < 0.01
