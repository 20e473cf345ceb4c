# SPDX-License-Identifier: GPL-3.0-or-later
"""Vertex-group weights carried from the object's vertices to every vertex of its tet mesh
(plain numpy, no bpy): what a per-tet setting such as a scale region needs."""
import numpy as np


def tet_vertex_weights(mesh, point_weights, embedding=None, sweeps=200, tolerance=1e-5):
    """(#V,) weights in [0, 1] on the vertices of the TetMesh from (#P,) weights of the object's
    points: the tet mesh's own leading vertices (mesh bind) or the points embedded in the cage.

    Vertices a point gives a value to keep it (a cage vertex takes the barycentric-weighted mean
    of the points around it); the others (interior vertices, empty cage cells) are filled by
    Jacobi sweeps of the graph Laplacian over the tet edges, a discrete harmonic extension, so a
    region painted on the surface reaches through the volume it encloses."""
    w = np.asarray(point_weights, dtype=np.float64)
    n = mesh.num_vertices
    values, known = np.zeros(n), np.zeros(n, dtype=bool)
    if embedding is None:
        values[:len(w)], known[:len(w)] = w, True
    else:
        vertices, bary = embedding.vertices.ravel(), embedding.bary.ravel()
        mass = np.bincount(vertices, bary, minlength=n)
        total = np.bincount(vertices, bary * np.repeat(w, 4), minlength=n)
        known = mass > 1e-12
        values[known] = total[known] / mass[known]
    if known.all():
        return values
    tets = mesh.tets
    edges = np.concatenate([tets[:, [a, b]] for a in range(4) for b in range(a + 1, 4)])
    edges = np.unique(np.sort(edges, axis=1), axis=0)
    ends = np.concatenate([edges, edges[:, ::-1]])
    degree = np.bincount(ends[:, 0], minlength=n).astype(np.float64)
    free = ~known & (degree > 0)
    values[~known] = values[known].mean() if known.any() else 0.0  # a start near the answer
    for _ in range(sweeps):
        mean = np.bincount(ends[:, 0], values[ends[:, 1]], minlength=n)
        mean[free] /= degree[free]
        change = np.abs(mean[free] - values[free]).max() if free.any() else 0.0
        values[free] = mean[free]
        if change < tolerance:
            break
    return np.clip(values, 0.0, 1.0)
