"""TetGen runs in the tetdeform_mesher child process (mesher.py): its crashes, aborts and endless
loops become errors naming the cause, and this interpreter lives on to mesh the next surface."""
import os
import shutil
import stat
import threading

import numpy as np
import pytest

import tetdeform as td
from tetdeform import mesher
from conftest import cube_surface
from test_dense_cases import uv_sphere
from test_meshing import _surface_of

INPUTS = os.path.join(os.path.dirname(__file__), "mesher_inputs")


def read_case(name):
    """A surface found by tests/fuzz/fuzz_tetrahedralize (written with TETDEFORM_FUZZ_DUMP): OBJ
    vertices and faces, and the options in its first line."""
    with open(os.path.join(INPUTS, name)) as f:
        lines = f.read().splitlines()
    options = {k: float(v) for k, v in (item.split("=") for item in lines[0][1:].split())}
    V = np.array([[float(x) for x in line.split()[1:]] for line in lines if line[:2] == "v "])
    F = np.array([[int(i) - 1 for i in line.split()[1:]] for line in lines if line[:2] == "f "])
    return V, F, options


def assert_still_meshes():
    """The interpreter survived and TetGen (in a fresh child) still works."""
    V, F = cube_surface()
    mesh = td.tetrahedralize(V, F)
    assert mesh.num_tets > 0 and mesh.volume == pytest.approx(1.0)


def test_the_mesher_matches_the_promise_of_tetrahedralize():
    # (test_meshing.py checks the refinement bounds, through the mesher as well.)
    V, F = cube_surface(size=2.0)
    mesh = td.tetrahedralize(V, F)
    assert np.array_equal(mesh.vertices[:len(V)], V) and mesh.num_surface_vertices == len(V)
    assert mesh.flipped_count == 0 and mesh.volume == pytest.approx(8.0)
    assert (mesh.tet_volumes > 0).all()


def test_a_refinement_that_never_ends_is_stopped_at_the_time_limit():
    # Found by the fuzzer: a cube whose corner is pushed to within 1 of a neighbour at the scale
    # 1e6. It passes the surface check; as a user cage (Steiner points allowed on the surface)
    # with quality 4, TetGen splits the sliver faces on and on (over 60 s, docs/hardening.md).
    V, F, options = read_case("refinement_hang.obj")
    assert td.check_surface(V, F).ok
    with pytest.raises(RuntimeError, match="cage: tetrahedralize: TetGen did not finish within 2 s"):
        td.cage(V, F, kind="user", quality=options["quality"],
                max_relative_volume=options["max_relative_volume"], time_limit=2)
    assert_still_meshes()


def test_a_tiny_volume_bound_is_stopped_at_the_time_limit():
    # 2.1e-8 of the box allows 4.8e7 tets: accepted, but minutes of work and gigabytes.
    V, F = _surface_of(td.bar((2, 2, 8), (1.0, 1.0, 4.0)))
    with pytest.raises(RuntimeError, match="did not finish within 1.5 s"):
        td.tetrahedralize(V, F, max_relative_volume=2.1e-8, time_limit=1.5)
    assert_still_meshes()


def test_a_tetgen_assert_is_an_error_naming_the_signal():
    # Found by the fuzzer: a plain cube of side 1e150. TetGen's point location fails its own
    # assert() and aborts: in-process that would end Blender.
    V, F, options = read_case("huge_cube_assert.obj")
    assert td.check_surface(V, F).ok
    with pytest.raises(RuntimeError, match=r"TetGen crashed \(SIGABRT.*Assertion .* failed"):
        td.tetrahedralize(V, F, quality=options["quality"],
                          max_relative_volume=options["max_relative_volume"])
    assert_still_meshes()


def test_a_hang_is_cancelled_from_another_thread():
    V, F, options = read_case("refinement_hang.obj")
    token = td.CancelToken()
    threading.Timer(0.5, token.cancel).start()
    with pytest.raises(RuntimeError, match="cage: tetrahedralize: cancelled"):
        td.cage(V, F, kind="user", quality=options["quality"],
                max_relative_volume=options["max_relative_volume"], time_limit=600, cancel=token)
    assert_still_meshes()


def test_a_request_larger_than_the_pipe_reaches_the_mesher_while_a_cancel_is_polled(monkeypatch):
    # With a cancel token the mesher is waited for in short steps. The request (here 95 kB,
    # the pipe holds 64 kB) must still be written whole however short the step: Python's
    # communicate() does not go on writing the input when called again after a timeout, and
    # the mesher then waited for the rest of it until the time limit (and the limit, counted
    # in steps, came 11 times later than its 20 s).
    monkeypatch.setattr(mesher, "_POLL_SECONDS", 1e-4)
    V, F = uv_sphere(64, 32)
    mesh = td.tetrahedralize(V, F, time_limit=20, cancel=td.CancelToken())
    assert mesh.num_surface_vertices == len(V) and mesh.flipped_count == 0


def test_a_user_cage_goes_through_the_mesher_too():
    CV, CF = cube_surface(size=1.4)
    cage = td.cage(CV - 0.2, CF, kind="user", max_relative_volume=0.01)
    assert cage.num_tets > 0 and cage.volume == pytest.approx(1.4 ** 3)
    V, F, _ = read_case("huge_cube_assert.obj")
    with pytest.raises(RuntimeError, match=r"cage: tetrahedralize: TetGen crashed \(SIGABRT"):
        td.cage(V, F, kind="user", quality=1, max_relative_volume=0.1)


def test_tetgen_errors_keep_their_messages_and_types():
    # Two cubes 1e-12 apart pass our surface check; TetGen sees their facets intersect.
    V, F = cube_surface()
    V2 = np.vstack([V, V + (0, 0, 1 + 1e-12)])
    F2 = np.vstack([F, F + 8])
    assert td.check_surface(V2, F2).ok
    with pytest.raises(RuntimeError, match="TetGen failed: the surface intersects itself"):
        td.tetrahedralize(V2, F2)
    # A box 1e-10 thin: TetGen merges its corners, which is an input error.
    with pytest.raises(ValueError, match="vertices TetGen merged"):
        td.tetrahedralize(V * (1, 1, 1e-10), F)
    with pytest.raises(ValueError, match="quality must be 0 \\(off\\) or at least 1"):
        td.tetrahedralize(V, F, quality=0.5)
    with pytest.raises(ValueError, match="time_limit must be a positive number"):
        td.tetrahedralize(V, F, time_limit=0)


def test_a_mesher_that_exits_or_answers_garbage_is_an_error(monkeypatch):
    V, F = cube_surface()
    monkeypatch.setattr(mesher, "EXECUTABLE", shutil.which("false"))
    with pytest.raises(RuntimeError, match="exited with status 1 without a reply"):
        td.tetrahedralize(V, F)
    monkeypatch.setattr(mesher, "EXECUTABLE", shutil.which("cat"))  # echoes the request
    with pytest.raises(RuntimeError, match="malformed reply"):
        td.tetrahedralize(V, F)
    monkeypatch.setattr(mesher, "EXECUTABLE", os.path.join(INPUTS, "no-such-mesher"))
    with pytest.raises(RuntimeError, match="mesher .* is missing"):
        td.tetrahedralize(V, F)


def test_a_mesher_unpacked_without_its_mode_bits_is_made_executable(monkeypatch, tmp_path):
    # Python's zipfile, which installs add-ons in Blender, drops the executable bit.
    copy = tmp_path / "tetdeform_mesher"
    shutil.copyfile(mesher.EXECUTABLE, copy)
    os.chmod(copy, 0o644)
    # An unpacked zip's mesher finds TetGen in lib/ beside it ($ORIGIN/lib), as the copy must.
    lib = os.path.join(os.path.dirname(mesher.EXECUTABLE), "lib")
    if os.path.isdir(lib):
        os.symlink(lib, tmp_path / "lib")
    monkeypatch.setattr(mesher, "EXECUTABLE", str(copy))
    V, F = cube_surface()
    assert td.tetrahedralize(V, F).num_tets > 0
    assert os.stat(copy).st_mode & stat.S_IXUSR
