"""Fine Voxel Cages (issue 27, items 3 and 4): the null space of the embedded points' rows kept
sparse, so that a fine cage binds and solves in memory that grows with its size, with the
results the dense basis gave; and loose vertices, which must not size the cage."""
import os
import resource
import subprocess
import sys

import numpy as np

import tetdeform.api as td
from conftest import NUMERICAL
from surface_figures import arm, arm_bend, arm_constraints

HERE = os.path.dirname(os.path.abspath(__file__))

# The arm in a Resolution 64 Voxel Cage (38,016 tets), solved by the dense null-space basis
# (the eigenvectors of each group's C^T C) before it became sparse: cage vertices 2000, 4000 and
# 6000 (near the bend) and the sum of |positions|.
DENSE_BASIS_ROWS = {2000: (-3.977204820585e-01, 2.399808115932e-01, -2.485497911705e-01),
                    4000: (8.775134533335e-01, -1.054263986389e-03, 6.450740880992e-02),
                    6000: (3.447741032835e-01, 5.018758486595e-02, -1.138589231308e-01)}
DENSE_BASIS_SUM = 10806.332364839402


def bent_arm(resolution, **options):
    """(cage, result) of issue 27's arm bent and twisted 90 degrees in a Voxel Cage."""
    V, F = arm()
    anchors, handle = arm_constraints(V)
    cage = td.cage(V, F, resolution=resolution)
    result = td.deform(cage, anchors, [handle], [arm_bend()], embedding=td.embed(cage, V),
                       **options)
    return cage, result


@NUMERICAL  # the Resolution 64 solve; smaller cage solves cross the sparse basis too
def test_fine_cage_solves_as_the_dense_basis_did():
    cage, result = bent_arm(64)
    assert cage.num_tets == 38016
    assert result.ok and result.stats["status"] == "converged"
    assert result.stats["inverted"] == 0 and result.stats["handle_error"] < 1e-6
    for vertex, row in DENSE_BASIS_ROWS.items():
        assert np.abs(result.positions[vertex] - row).max() < 1e-6
    assert abs(np.abs(result.positions).sum() - DENSE_BASIS_SUM) < 1e-5


def peak_megabytes(resolution):
    """(tets, peak resident MB) of a child process that binds the arm in a Voxel Cage of this
    Resolution and runs one Newton iteration: the constraint set-up and the reduced system."""
    code = ("import resource, sys; sys.path.insert(0, sys.argv[1]); import test_cage_scale as t; "
            f"cage, _ = t.bent_arm({resolution}, max_iterations=1); "
            "print(cage.num_tets, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)")
    out = subprocess.run([sys.executable, "-c", code, HERE], check=True, capture_output=True,
                         text=True).stdout.split()
    return int(out[-2]), int(out[-1]) / 1024.0


@NUMERICAL  # peak memory means nothing under ASan's shadow memory, and took 122 s there
def test_fine_cage_memory_grows_with_its_tets():
    """From Resolution 48 to 96 the dense basis took 15.5 kB more a tet (its Z^T H Z dense over
    each group of rows: 1.42 GB at 96, past 9 GB at 128); the sparse one takes 3.4 kB."""
    tets_small, small = peak_megabytes(48)
    tets_large, large = peak_megabytes(96)
    per_tet = (large - small) * 1024.0 / (tets_large - tets_small)
    assert tets_large == 108192 and per_tet < 6.0, f"{per_tet:.1f} kB a tet"


def test_loose_vertex_does_not_size_the_cage():
    """A vertex in no face, far outside the body, leaves the cage as it is; it is still
    embedded (from the nearest tet) and counted, and moves with the cage."""
    V, F = arm()
    stray = np.vstack([V, [[3.0, 3.0, 0.0]]])
    cage, with_stray = td.cage(V, F), td.cage(stray, F)
    assert with_stray.num_tets == cage.num_tets
    assert np.array_equal(with_stray.vertices, cage.vertices)
    embedding = td.embed(with_stray, stray)
    assert embedding.num_points == len(stray) and embedding.outside == 1
    anchors, handle = arm_constraints(V)
    result = td.deform(with_stray, anchors, [handle], [arm_bend()], embedding=embedding)
    assert result.ok and result.stats["inverted"] == 0
    assert np.isfinite(result.points[-1]).all()
    assert np.linalg.norm(result.points[-1] - stray[-1]) > 0.1
