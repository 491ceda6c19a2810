"""Rotations as numpy arrays for the 3D view: quaternions of directions and of matrices,
and the box equivalent to an inertia tensor.

Quaternions are (w, x, y, z), as viser takes them, with w ≥ 0.
"""

from __future__ import annotations

import numpy as np

__all__ = ["equivalent_box", "quat_from_matrix", "quat_from_z"]


def quat_from_z(d: np.ndarray) -> np.ndarray:
    """Unit quaternions (w, x, y, z) of the shortest rotation taking +z to the unit
    vectors ``d`` (shape (..., 3)); shape (..., 4). For d = −z, a half turn about x.

    >>> quat_from_z(np.array([1.0, 0.0, 0.0])).round(4) + 0.0   # a quarter turn about y
    array([[0.7071, 0.    , 0.7071, 0.    ]])
    """
    d = np.atleast_2d(np.asarray(d, float))
    # q = (1 + z·d, z × d) normalised; z × d = (−d_y, d_x, 0)
    w = 1.0 + d[..., 2]
    q = np.stack([w, -d[..., 1], d[..., 0], np.zeros_like(w)], axis=-1)
    norm = np.linalg.norm(q, axis=-1, keepdims=True)
    flip = norm[..., 0] < 1e-9
    q = np.where(norm > 1e-9, q / np.where(norm > 1e-9, norm, 1.0), 0.0)
    q[flip] = (0.0, 1.0, 0.0, 0.0)
    return q


def quat_from_matrix(R: np.ndarray) -> np.ndarray:
    """Unit quaternions (w, x, y, z) of rotation matrices ``R`` (shape (..., 3, 3)),
    by Shepperd's method (the largest of w, x, y, z is computed from the diagonal, so no
    division by a small number).

    >>> quat_from_matrix(np.eye(3)).tolist()
    [1.0, 0.0, 0.0, 0.0]
    """
    R = np.asarray(R, float)
    m00, m11, m22 = R[..., 0, 0], R[..., 1, 1], R[..., 2, 2]
    tr = m00 + m11 + m22
    cand = np.stack([tr, m00, m11, m22], axis=-1)
    k = np.argmax(cand, axis=-1)
    q = np.empty((*R.shape[:-2], 4))
    # w largest
    s = np.sqrt(np.maximum(1.0 + tr, 1e-12)) * 2
    qw = np.stack(
        [
            s / 4,
            (R[..., 2, 1] - R[..., 1, 2]) / s,
            (R[..., 0, 2] - R[..., 2, 0]) / s,
            (R[..., 1, 0] - R[..., 0, 1]) / s,
        ],
        axis=-1,
    )
    s = np.sqrt(np.maximum(1.0 + m00 - m11 - m22, 1e-12)) * 2
    qx = np.stack(
        [
            (R[..., 2, 1] - R[..., 1, 2]) / s,
            s / 4,
            (R[..., 0, 1] + R[..., 1, 0]) / s,
            (R[..., 0, 2] + R[..., 2, 0]) / s,
        ],
        axis=-1,
    )
    s = np.sqrt(np.maximum(1.0 + m11 - m00 - m22, 1e-12)) * 2
    qy = np.stack(
        [
            (R[..., 0, 2] - R[..., 2, 0]) / s,
            (R[..., 0, 1] + R[..., 1, 0]) / s,
            s / 4,
            (R[..., 1, 2] + R[..., 2, 1]) / s,
        ],
        axis=-1,
    )
    s = np.sqrt(np.maximum(1.0 + m22 - m00 - m11, 1e-12)) * 2
    qz = np.stack(
        [
            (R[..., 1, 0] - R[..., 0, 1]) / s,
            (R[..., 0, 2] + R[..., 2, 0]) / s,
            (R[..., 1, 2] + R[..., 2, 1]) / s,
            s / 4,
        ],
        axis=-1,
    )
    q = np.choose(k[..., None], [qw, qx, qy, qz]) if q.ndim > 1 else [qw, qx, qy, qz][int(k)]
    q = q * np.where(q[..., :1] < 0, -1.0, 1.0)  # w ≥ 0: one quaternion per rotation
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def equivalent_box(mass: float, inertia: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The solid box with the same mass and inertia about its centre: side lengths along
    the principal axes and ``R_body_principal`` (columns: principal axes).

    A box of sides a, b, c has I₁ = m (b² + c²)/12, … so a² = 6 (I₂ + I₃ − I₁)/m, …
    Inertias that violate the triangle inequality (no real body) are drawn as 2 cm plates.

    >>> sides, _ = equivalent_box(12.0, np.diag([2.0, 5.0, 5.0]))   # 1 × 2 × 2 box
    >>> sides.round(6).tolist()
    [2.0, 1.0, 1.0]
    """
    inertia = 0.5 * (inertia + inertia.T)
    moments, axes = np.linalg.eigh(inertia)
    if np.linalg.det(axes) < 0:
        axes[:, 2] *= -1  # a rotation, not a reflection
    total = moments.sum()
    sq = 6.0 * (total - 2.0 * moments) / max(mass, 1e-9)
    sides = np.sqrt(np.clip(sq, 0.02**2, None))
    # eigh sorts the moments ascending; keep them in body order where possible
    return sides, axes
