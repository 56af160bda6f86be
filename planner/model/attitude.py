"""Unit quaternions ``[x, y, z, w]`` (Pinocchio's order) and attitude deviation angles."""

from __future__ import annotations

import numpy as np


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a * b`` of quaternions (..., 4) in [x, y, z, w] order."""
    ax, ay, az, aw = np.moveaxis(a, -1, 0)
    bx, by, bz, bw = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ],
        axis=-1,
    )


def quat_exp(rotvec: np.ndarray) -> np.ndarray:
    """Quaternion (..., 4) of the rotation vector ``rotvec`` (..., 3) [rad]."""
    rotvec = np.asarray(rotvec, dtype=float)
    angle = np.linalg.norm(rotvec, axis=-1, keepdims=True)
    half = 0.5 * angle
    # sin(a/2)/a, with its series where a is tiny (avoids 0/0 and keeps full precision)
    small = angle < 1e-6
    safe = np.where(small, 1.0, angle)
    coef = np.where(small, 0.5 - angle**2 / 48.0, np.sin(half) / safe)
    return np.concatenate([coef * rotvec, np.cos(half)], axis=-1)


def quat_conj(q: np.ndarray) -> np.ndarray:
    """Conjugate (inverse for unit quaternions)."""
    return np.concatenate([-q[..., :3], q[..., 3:]], axis=-1)


def quat_to_rot(q: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of unit quaternions (..., 4)."""
    x, y, z, w = np.moveaxis(q, -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
            np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
            np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


def rot_to_zyx(r: np.ndarray) -> np.ndarray:
    """Roll, pitch, yaw (..., 3) [rad] of R = Rz(yaw) Ry(pitch) Rx(roll)."""
    roll = np.arctan2(r[..., 2, 1], r[..., 2, 2])
    pitch = -np.arcsin(np.clip(r[..., 2, 0], -1.0, 1.0))
    yaw = np.arctan2(r[..., 1, 0], r[..., 0, 0])
    return np.stack([roll, pitch, yaw], axis=-1)


def relative_attitude(quats: np.ndarray, reference=None) -> np.ndarray:
    """Quaternions (N, 4) of R_ref(t)^T R(t): the attitude relative to ``reference`` (N, 4),
    a drifting base's motion under its momentum alone, or to the start attitude (None)."""
    quats = np.asarray(quats, dtype=float)
    ref = quats[:1] if reference is None else np.asarray(reference, dtype=float)
    return quat_mul(quat_conj(ref), quats)


def deviation_deg(quats: np.ndarray, reference=None) -> np.ndarray:
    """Base-attitude deviation (N, 3) [deg]: roll, pitch, yaw (ZYX) of R_ref^T R(t), where
    R_ref is the start attitude R(0) or ``reference`` (N, 4) (:func:`relative_attitude`)."""
    return np.rad2deg(rot_to_zyx(quat_to_rot(relative_attitude(quats, reference))))


def rotation_angle_deg(quats: np.ndarray, reference=None) -> np.ndarray:
    """Base-attitude error as one angle (N,) [deg]: the geodesic angle of R_ref^T R(t)
    (0 to 180 deg), R_ref the start attitude or ``reference`` as in :func:`deviation_deg`."""
    rel = relative_attitude(quats, reference)
    return np.rad2deg(2.0 * np.arctan2(np.linalg.norm(rel[:, :3], axis=1), np.abs(rel[:, 3])))


def cumulative_product(q0: np.ndarray, steps: np.ndarray) -> np.ndarray:
    """Quaternions ``q0 * d_1 * ... * d_k`` for k = 0..K, as (K + 1, 4).

    An associative (Hillis-Steele) scan: log2(K) vectorised passes instead of K
    sequential products, and each result carries only O(log K) rounding steps.
    """
    prefix = np.array(steps, dtype=float, copy=True)
    offset = 1
    while offset < len(prefix):
        prefix[offset:] = quat_mul(prefix[:-offset], prefix[offset:])
        offset *= 2
    out = np.empty((len(steps) + 1, 4))
    out[0] = q0
    out[1:] = quat_mul(np.broadcast_to(q0, prefix.shape), prefix)
    return out


def dexpinv_body(omega_vec: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Inverse differential of exp for R' = R [w x] (body rates), truncated at 4th order.

    If R(t) = R_k exp(Omega(t)), then Omega' = w + Omega x w / 2 + Omega x (Omega x w) / 12 + O(|Omega|^4).
    """
    c1 = np.cross(omega_vec, w)
    return w + 0.5 * c1 + np.cross(omega_vec, c1) / 12.0
