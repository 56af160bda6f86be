"""Eigen-decomposition of small symmetric CasADi SX matrices by cyclic Jacobi rotations.

Straight-line code (no branches, no trigonometry), so that the compiled C_err map of
:func:`planner.analysis.energy.subchain_map` stays short C code for the batch evaluator.
"""

from __future__ import annotations

import casadi as ca

from planner.model.guards import DIV_GUARD

JACOBI_SWEEPS = 6  # cyclic sweeps; quadratic convergence reaches double precision for k <= 4 well before


def jacobi_eigh_sx(a, sweeps: int = JACOBI_SWEEPS, vectors: bool = True):
    """Eigen-decomposition of a small symmetric SX matrix by cyclic Jacobi rotations.

    Branch-free and trigonometry-free (the rotation's tangent ``|t| <= 1`` from the
    classic formula, written so that a zero off-diagonal entry gives t = 0), so it
    compiles into short straight-line C for the batch evaluator.

    Returns eigenvalues (list of k SX) and, with ``vectors``, the eigenvectors (list of
    k columns, each a list of k SX), in no particular order.
    """
    k = a.shape[0]
    m = [[a[i, j] for j in range(k)] for i in range(k)]
    v = [[ca.SX(1.0 if i == j else 0.0) for j in range(k)] for i in range(k)]
    for _ in range(sweeps):
        for p in range(k - 1):
            for q in range(p + 1, k):
                app, aqq = m[p][p], m[q][q]
                # converged entries are set to zero: further rotations would drive them into
                # subnormal numbers, which are two orders of magnitude slower to compute with
                apq = ca.if_else(ca.fabs(m[p][q]) <= 1e-18 * (ca.fabs(app) + ca.fabs(aqq)), 0.0, m[p][q])
                d = aqq - app
                # t = tan(theta) with tan(2 theta) = 2 a_pq / (a_qq - a_pp), the smaller root
                t = (
                    ca.if_else(d >= 0, 2.0, -2.0)
                    * apq
                    / ca.fmax(ca.fabs(d) + ca.sqrt(d * d + 4.0 * apq * apq), DIV_GUARD)
                )
                c = 1.0 / ca.sqrt(1.0 + t * t)
                s = t * c
                for r in range(k):
                    if r in (p, q):
                        continue
                    arp, arq = m[r][p], m[r][q]
                    m[r][p] = m[p][r] = c * arp - s * arq
                    m[r][q] = m[q][r] = s * arp + c * arq
                m[p][p] = app - t * apq
                m[q][q] = aqq + t * apq
                m[p][q] = m[q][p] = ca.SX(0.0)
                if vectors:
                    for r in range(k):
                        vrp, vrq = v[r][p], v[r][q]
                        v[r][p] = c * vrp - s * vrq
                        v[r][q] = s * vrp + c * vrq
    values = [m[i][i] for i in range(k)]
    return values, ([[v[r][i] for r in range(k)] for i in range(k)] if vectors else None)


def smallest_eigenpair_sx(a, sweeps: int = JACOBI_SWEEPS):
    """Smallest eigenvalue (SX) and its unit eigenvector (SX column) of a symmetric SX matrix."""
    values, vectors = jacobi_eigh_sx(a, sweeps)
    best, vec = values[0], vectors[0]
    for val, col in zip(values[1:], vectors[1:]):
        smaller = val < best
        best = ca.if_else(smaller, val, best)
        vec = [ca.if_else(smaller, x, y) for x, y in zip(col, vec)]
    return best, ca.vertcat(*vec)


def smallest_eigenvalue_sx(a, sweeps: int = JACOBI_SWEEPS):
    """Smallest eigenvalue (SX) of a symmetric SX matrix."""
    values, _ = jacobi_eigh_sx(a, sweeps, vectors=False)
    best = values[0]
    for val in values[1:]:
        best = ca.fmin(best, val)
    return best
