"""Deformation learning's input (the paper's Sec. 5.4, Eq. 9): the example poses a
Deformation blends."""
import numpy as np

from . import validate as check


def example_poses(mesh, examples, example_rest):
    """(list of example poses, source rest or None) for learning, checked: each (#V, 3) and
    finite, none the rest pose itself and no two the same (a pose given twice, or the rest
    again, leaves its weights undetermined)."""
    if examples is None:
        return [], None
    if not isinstance(examples, (list, tuple)) or len(examples) == 0:
        raise ValueError("examples must be a non-empty list of (#V, 3) poses")
    rest = (mesh.vertices if example_rest is None
            else check.points(example_rest, "example_rest", mesh.num_vertices))
    poses = [check.points(x, f"example {i}", mesh.num_vertices) for i, x in enumerate(examples)]
    size = float(np.ptp(rest, axis=0).max()) or 1.0
    for i, pose in enumerate(poses):
        if np.abs(pose - rest).max() <= 1e-9 * size:
            raise ValueError(f"example {i} is the rest pose itself: it teaches nothing (the rest "
                             "pose is already an example with include_rest)")
        for j in range(i):
            if np.abs(pose - poses[j]).max() <= 1e-9 * size:
                raise ValueError(f"examples {j} and {i} are the same pose")
    return poses, (None if example_rest is None else rest)
