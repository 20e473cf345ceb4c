"""The morph's peers, as test-side baselines (numpy only): the linear blend (1-t) M0 + t M1 that
Blender's shape keys do, and as-rigid-as-possible interpolation (Alexa, Cohen-Or, Levin 2000):
per tet the affine map J = R S (polar), J_t = slerp(I, R, t) ((1-t) I + t S) with the rotation
taken the short way, then the positions that fit the J_t in least squares (volume weighted),
anchors held at their blend (or, without anchors, vertex 0 held and the centroid blended)."""
import numpy as np


def edge_matrices(X, T):
    """(#T, 3, 3) edge matrices [x1-x0, x2-x0, x3-x0] as columns."""
    return np.stack([X[T[:, k]] - X[T[:, 0]] for k in (1, 2, 3)], axis=2)


def linear_blend(M0, M1, t):
    return (1 - t) * M0 + t * M1


def _rotation_log(R):
    """Rotation vectors (#T, 3) of rotations R (#T, 3, 3), angle in [0, pi]: the short way."""
    cos = np.clip((np.trace(R, axis1=1, axis2=2) - 1) / 2, -1, 1)
    angle = np.arccos(cos)
    axis = np.stack([R[:, 2, 1] - R[:, 1, 2], R[:, 0, 2] - R[:, 2, 0], R[:, 1, 0] - R[:, 0, 1]], 1)
    s = np.linalg.norm(axis, axis=1)
    near_pi = s < 1e-9
    axis = np.where(near_pi[:, None], 0.0, axis / np.maximum(s, 1e-300)[:, None])
    if near_pi.any():  # angle ~ 0 or ~ pi: axis from the symmetric part
        for i in np.flatnonzero(near_pi & (angle > 1.0)):
            w, v = np.linalg.eigh(R[i] + R[i].T)
            axis[i] = v[:, -1]
    return axis * angle[:, None]


def _rotation_exp(r):
    angle = np.linalg.norm(r, axis=1)
    k = r / np.maximum(angle, 1e-300)[:, None]
    K = np.zeros((len(r), 3, 3))
    K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -k[:, 2], k[:, 1], -k[:, 0]
    K -= np.transpose(K, (0, 2, 1))
    s, c = np.sin(angle)[:, None, None], np.cos(angle)[:, None, None]
    return np.eye(3) + s * K + (1 - c) * K @ K


class ArapInterpolation:
    """Alexa et al. 2000 between M0 and M1 (#V, 3) over tets T; anchors optional."""

    def __init__(self, M0, M1, T, anchors=None):
        self.M0, self.M1, self.T = M0, M1, T
        A0 = edge_matrices(M0, T)
        J = edge_matrices(M1, T) @ np.linalg.inv(A0)
        U, _, Vt = np.linalg.svd(J)
        D = np.ones((len(T), 3))
        D[:, 2] = np.sign(np.linalg.det(U @ Vt))
        R = U @ (D[:, :, None] * Vt)
        self.log_R = _rotation_log(R)
        self.S = np.transpose(R, (0, 2, 1)) @ J
        # J(X) = X_e^T G_e per tet, G_e = [[-1,-1,-1], I] A0^-1 (4 x 3).
        G = np.concatenate([-np.ones((1, 3)), np.eye(3)]) @ np.linalg.inv(A0)  # (#T, 4, 3)
        vol = np.abs(np.linalg.det(A0)) / 6
        n = len(M0)
        L = np.zeros((3 * len(T), n))  # rows: tet e, column j of J; L x = vec of J[c, :]
        for a in range(4):
            np.add.at(L, (np.arange(3 * len(T)), np.repeat(T[:, a], 3)), G[:, a, :].ravel())
        self.W = np.repeat(np.sqrt(vol), 3)[:, None]
        self.L = self.W * L
        self.fixed = np.asarray(anchors if anchors is not None and len(anchors) else [0])
        self.anchored = anchors is not None and len(anchors) > 0
        free = np.setdiff1d(np.arange(n), self.fixed)
        self.free = free
        Lf = self.L[:, free]
        self.normal = np.linalg.cholesky(Lf.T @ Lf)

    def __call__(self, t):
        Jt = _rotation_exp(t * self.log_R) @ ((1 - t) * np.eye(3) + t * self.S)
        blend = linear_blend(self.M0, self.M1, t)
        X = blend.copy()
        rhs = (self.W * Jt.transpose(0, 2, 1).reshape(-1, 3))  # rows (e, j), columns c = J[c, j]
        rhs = rhs - self.L[:, self.fixed] @ X[self.fixed]
        b = self.L[:, self.free].T @ rhs
        y = np.linalg.solve(self.normal, b)
        X[self.free] = np.linalg.solve(self.normal.T, y)
        if not self.anchored:
            X += blend.mean(axis=0) - X.mean(axis=0)
        return X


def inverted(X, T):
    return int((np.linalg.det(edge_matrices(X, T)) <= 0).sum())


def volume(X, T):
    return float(np.linalg.det(edge_matrices(X, T)).sum() / 6)


def face_turn(R0, X, face, previous):
    """Mean turn (radians) of face's vertices about its centroid from R0 to X in the x-y plane,
    each unwrapped against previous."""
    c, c0 = X[face].mean(0), R0[face].mean(0)
    a = (np.arctan2(X[face, 1] - c[1], X[face, 0] - c[0])
         - np.arctan2(R0[face, 1] - c0[1], R0[face, 0] - c0[0]))
    a = a + 2 * np.pi * np.round((previous - a) / (2 * np.pi))
    return float(a.mean())
