"""Fixtures for the plain-Python API tests (PYTHONPATH=addon, /usr/bin/python3.11 -m pytest)."""
import numpy as np
import pytest

import tetdeform as td

# The slowest numerical cases: their code paths cross the bindings in quicker cases too, so the
# sanitizer run (scripts/test-sanitizers.sh) leaves them out with -m "not numerical".
NUMERICAL = pytest.mark.numerical


def pytest_configure(config):
    config.addinivalue_line("markers", "numerical: a slow numerical case that the sanitizer run "
                                       "leaves out (quicker cases cross the same code)")


def bend_transform(length, degrees, width=1.0):
    """4x4 transform of a bar's top face (bar [0,w]^2 x [0,length]) bent along a circle whose
    arc keeps the centreline length."""
    a = np.radians(degrees)
    r = length / a
    rotation = np.eye(4)
    rotation[:3, :3] = [[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]]
    to_origin, to_end = np.eye(4), np.eye(4)
    to_origin[:3, 3] = (-width / 2, -width / 2, -length)
    to_end[:3, 3] = (width / 2 + r * (1 - np.cos(a)), width / 2, r * np.sin(a))
    return to_end @ rotation @ to_origin


@pytest.fixture(scope="session")
def bar():
    """A 1 x 1 x 6 bar of 4 x 4 x 24 cubes, with its bottom and top vertex indices."""
    mesh = td.bar((4, 4, 24), (1.0, 1.0, 6.0))
    z = mesh.vertices[:, 2]
    return mesh, np.flatnonzero(z < 1e-9), np.flatnonzero(z > 6.0 - 1e-9)


@pytest.fixture(scope="session")
def small_bar():
    """A 1 x 1 x 4 bar of 2 x 2 x 8 cubes, with its bottom and top vertex indices."""
    mesh = td.bar((2, 2, 8), (1.0, 1.0, 4.0))
    z = mesh.vertices[:, 2]
    return mesh, np.flatnonzero(z < 1e-9), np.flatnonzero(z > 4.0 - 1e-9)


def cube_surface(size=1.0, open_top=False):
    """The 8-vertex, 12-triangle closed cube [0,size]^3 (outward facing), or without its top."""
    V = size * np.array([[x, y, z] for z in (0, 1) for y in (0, 1) for x in (0, 1)], float)
    F = [[0, 2, 1], [1, 2, 3],      # bottom z=0
         [4, 5, 6], [5, 7, 6],      # top z=1
         [0, 1, 4], [1, 5, 4],      # y=0
         [2, 6, 3], [3, 6, 7],      # y=1
         [0, 4, 2], [2, 4, 6],      # x=0
         [1, 3, 5], [3, 7, 5]]      # x=1
    if open_top:
        F = F[:2] + F[4:]
    return V, np.array(F, dtype=np.int32)
