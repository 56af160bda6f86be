"""Reaction null space (paper section 3): projector, bases, the B / n decomposition.

All functions take numpy arrays and work on a single matrix (m, n) or a batch (N, m, n).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from planner.errors import PlannerError
from planner.model.guards import DIV_GUARD


def projector(mwm: np.ndarray, rcond: float = 1e-12) -> np.ndarray:
    """P_RNS = E - M~_wm^+ M~_wm (eq. 4), shape (..., n, n)."""
    pinv = np.linalg.pinv(mwm, rcond=rcond)
    n = mwm.shape[-1]
    return np.eye(n) - pinv @ mwm


def null_basis(mwm: np.ndarray, tol: float = 1e-10) -> np.ndarray:
    """Orthonormal basis (n, n - rank) of the reaction null space of one M~_wm (3, n).

    ``tol`` is relative to the largest singular value.
    """
    _, s, vt = np.linalg.svd(mwm)
    rank = int(np.sum(s > tol * (s[0] if s.size else 1.0)))
    return vt[rank:].T


def cofactor_null_vector(mp):
    """Null vector n of an (m, m + 1) matrix from its signed maximal minors (eq. 5).

    n_i = (-1)^i det(M_p with column i removed); M_p n = 0 by Laplace expansion,
    and n is smooth in M_p (no sign flips as with an SVD). Works on numpy arrays
    (single or batched (..., m, m + 1)) and on CasADi SX/MX matrices.
    """
    if isinstance(mp, (ca.SX, ca.MX, ca.DM)):
        m, cols = mp.shape
        if cols != m + 1:
            raise PlannerError(f"cofactor null vector needs an (m, m+1) matrix, got {mp.shape}")
        return ca.vertcat(*[(-1) ** i * ca.det(mp[:, [j for j in range(cols) if j != i]]) for i in range(cols)])
    mp = np.asarray(mp, dtype=float)
    m, cols = mp.shape[-2:]
    if cols != m + 1:
        raise PlannerError(f"cofactor null vector needs an (m, m+1) matrix, got {mp.shape[-2:]}")
    return np.stack(
        [(-1) ** i * np.linalg.det(np.delete(mp, i, axis=-1)) for i in range(cols)],
        axis=-1,
    )


def decomposition(mwm: np.ndarray, positioning: np.ndarray, wrist: np.ndarray):
    """B(theta) (eq. 6) and the elbow vector n(theta) (eq. 5) of one M~_wm (3, n).

    Parameters
    ----------
    mwm : (3, n)
    positioning, wrist : index arrays of the positioning and wrist subchains

    Returns
    -------
    B : (len(positioning), len(wrist)) = -M~_wm,P^+ M~_wm,W
    nvec : (len(positioning),) cofactor null vector of M~_wm,P
    """
    mp, mwr = mwm[:, positioning], mwm[:, wrist]
    b = -np.linalg.pinv(mp) @ mwr
    return b, cofactor_null_vector(mp)


def singularity_measure(mwm: np.ndarray, positioning: np.ndarray) -> np.ndarray:
    """Smallest singular value of M~_wm,P [kg m^2]: closeness to an algorithmic singularity."""
    return np.linalg.svd(mwm[..., positioning], compute_uv=False)[..., -1]


def relative_residual(mwm: np.ndarray, qdot: np.ndarray, floor: float = 1e-12) -> np.ndarray:
    """|M~_wm qdot| / (|M~_wm|_2 |qdot|) per sample (N,); 0 where |qdot| < floor [rad/s]."""
    num = np.linalg.norm(np.einsum("...ij,...j->...i", mwm, qdot), axis=-1)
    mnorm = np.linalg.norm(mwm, ord=2, axis=(-2, -1))
    qn = np.linalg.norm(qdot, axis=-1)
    return np.where(qn < floor, 0.0, num / np.maximum(mnorm * qn, DIV_GUARD))
