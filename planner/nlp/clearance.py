"""Collision clearance inside the NLP: capsules around the URDF's geometry, conservative distances.

Every collision element of an arm body becomes a capsule that contains it (a cylinder:
its axis and radius; a sphere: a point and its radius; a box: a grid of capsules
along its longest side, each containing a cell of the cross-section), so a capsule
distance never exceeds the distance of the geometry the validity check measures with
coal. The base's box keeps its faces: the lower bound of a segment's distance to it is
``max_i (min over the segment of |x_i|) - h_i`` (the max of the per-axis minima is below
the minimum of the max), with smooth absolute values placed so that the bound stays
conservative.

Between two evaluation points a distance can fall by at most its Lipschitz bound in q
(:attr:`planner.collision.CollisionModel.pair_lipschitz`) times the joint travel: on an
interval, ``d(t) >= (d_k + d_k+1) / 2 - L . travel / 2``, the travel estimated from the
rates at both points (:meth:`ClearanceModel.travel_margin`). Each interval gets that
row as well as its points.

The checked pairs are the validity check's. A pair of capsules enters the NLP when its
margin-corrected clearance at the warm start is within ``check_distance_m``; after a
solve, the planner re-evaluates every pair on the solution and solves again with those
that came close (as TrajOpt does).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import coal
import numpy as np

from ..collision import ROOT_JOINT, CollisionModel
from ..errors import PlannerError
from .problem import NLPProblem, compile_point
from .reactionless import embed

ABS_SMOOTHING_M = 1e-3  # smooth |x| = sqrt(x^2 + eps^2) [m]
PARALLEL_TOL = 1e-9  # relative |d1 x d2|^2 below which two segments are treated as parallel
CONTACT_MARGIN_M = 5e-4  # [m] asked beyond the clearance: IPOPT meets rows to its tolerance only
RATE_SMOOTHING = 0.01  # [rad/s] smooth |qdot| in the margin (sqrt(v^2 + eps^2) >= |v|)
KS_RHO_PER_M = 500.0  # [1/m] soft minimum over a body pair's capsule rows (log(4)/500 = 3 mm below the min)
RELAX_EXTRA_M = 1e-3  # [m] a relaxed row starts this far inside its bound
SCREEN_BAND_M = 0.02  # capsule pairs this far beyond their body pair's closest one wait for a later round
BOX_CELLS = 2  # a box becomes BOX_CELLS x BOX_CELLS capsules along its longest side


@dataclass(frozen=True)
class Capsule:
    """A capsule of body ``body`` (link name): segment a-b in the joint frame, radius [m]."""

    body: str
    joint: int
    a: np.ndarray
    b: np.ndarray
    radius: float

    @property
    def is_point(self) -> bool:
        return bool(np.allclose(self.a, self.b))


def _capsules(body: str, go) -> list[Capsule]:
    """Capsules containing one collision element (a box: a grid of ``BOX_CELLS``^2 along its longest side)."""
    geo, place = go.geometry, go.placement
    R, p = np.asarray(place.rotation), np.asarray(place.translation)
    if isinstance(geo, (coal.Cylinder, coal.Capsule)):
        half, r = float(geo.halfLength), float(geo.radius)
        return [Capsule(body, go.parentJoint, p - R[:, 2] * half, p + R[:, 2] * half, r)]
    if isinstance(geo, coal.Sphere):
        return [Capsule(body, go.parentJoint, p.copy(), p.copy(), float(geo.radius))]
    if isinstance(geo, coal.Box):
        h = np.asarray(geo.halfSide, dtype=float)
        k = int(np.argmax(h))
        i, j = (ax for ax in range(3) if ax != k)
        cell = (2 * np.arange(BOX_CELLS) + 1 - BOX_CELLS) / BOX_CELLS  # cell centres in [-1, 1]
        r = float(np.hypot(h[i], h[j])) / BOX_CELLS
        out = []
        for ci in cell:
            for cj in cell:
                c = p + R[:, i] * h[i] * ci + R[:, j] * h[j] * cj
                out.append(Capsule(body, go.parentJoint, c - R[:, k] * h[k], c + R[:, k] * h[k], r))
        return out
    raise PlannerError(
        f"collision element of '{body}': {type(geo).__name__} is not supported by the NLP "
        "(cylinder, capsule, sphere, box)"
    )


def _abs_lower(x):
    return ca.sqrt(x**2 + ABS_SMOOTHING_M**2) - ABS_SMOOTHING_M


def _abs_upper(x):
    return ca.sqrt(x**2 + ABS_SMOOTHING_M**2)


def _norm(v):
    """|v| with a finite derivative where segments touch (the rows keep them apart)."""
    return ca.sqrt(ca.sumsqr(v) + 1e-12)


def _clamp(x):
    return ca.fmin(ca.fmax(x, 0.0), 1.0)


def segment_distance(p1, q1, p2, q2, point1: bool, point2: bool):
    """Distance between segments p1-q1 and p2-q2 (SX (3,) each); a 'point' segment has p = q.

    Ericson, Real-Time Collision Detection, 5.1.9, with the degenerate cases chosen
    structurally (a sphere is a point) and parallel segments by ``PARALLEL_TOL``.
    """
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    if point1 and point2:
        return _norm(r)
    if point1:  # closest point of segment 2 to p1
        t = _clamp(ca.dot(d2, r) / ca.dot(d2, d2))
        return _norm(p1 - (p2 + t * d2))
    if point2:
        s = _clamp(-ca.dot(d1, r) / ca.dot(d1, d1))
        return _norm(p1 + s * d1 - p2)
    a, e, f = ca.dot(d1, d1), ca.dot(d2, d2), ca.dot(d2, r)
    c, b = ca.dot(d1, r), ca.dot(d1, d2)
    denom = a * e - b**2
    # both branches of an SX if_else are evaluated: keep the one not taken finite
    parallel = denom <= PARALLEL_TOL * a * e
    s = ca.if_else(parallel, 0.0, _clamp((b * f - c * e) / ca.if_else(parallel, 1.0, denom)))
    t = (b * s + f) / e
    s = ca.if_else(t < 0.0, _clamp(-c / a), ca.if_else(t > 1.0, _clamp((b - c) / a), s))
    t = _clamp(t)
    return _norm(p1 + s * d1 - (p2 + t * d2))


def box_distance_bound(a, b, half):
    """A lower bound (smooth, conservative) of the distance from segment a-b to the box |x_i| <= half_i."""
    per_axis = [(_abs_lower(a[i]) + _abs_lower(b[i]) - _abs_upper(a[i] - b[i])) / 2 - half[i] for i in range(3)]
    return ca.mmax(ca.vertcat(*per_axis))


@dataclass(frozen=True)
class CapsulePair:
    """One row kind: capsules i, j (indices into ClearanceModel.capsules), or j = -1 for the base box."""

    pair: int  # index into CollisionModel.pairs
    i: int
    j: int

    @property
    def kind(self) -> str:
        return "box" if self.j < 0 else "seg"


class ClearanceModel:
    """The NLP's collision geometry of a robot over the driven joints (see the module docstring)."""

    def __init__(self, robot, cmodel: CollisionModel, driven: np.ndarray, q_hold: np.ndarray, clearance_m: float):
        self.robot, self.cmodel, self.driven, self.q_hold = robot, cmodel, np.asarray(driven), q_hold
        self.clearance_m = float(clearance_m)
        arm = set(robot.arm_ids)
        objs = cmodel.geom.geometryObjects
        self.capsules = [
            c for go in objs if go.parentJoint in arm for c in _capsules(cmodel.body_name[go.parentJoint], go)
        ]
        base = [go for go in objs if go.parentJoint == ROOT_JOINT]
        if len(base) != 1 or not isinstance(base[0].geometry, coal.Box):
            raise PlannerError(
                f"{robot.urdf.name}: the NLP's clearance needs the base as one box (got {len(base)} element(s))"
            )
        self.box_rot = np.asarray(base[0].placement.rotation)
        self.box_center = np.asarray(base[0].placement.translation)
        self.box_half = np.asarray(base[0].geometry.halfSide, dtype=float)
        base_body = cmodel.body_name[ROOT_JOINT]
        self.rows: list[CapsulePair] = []
        for k, p in enumerate(cmodel.pairs):
            ia = [i for i, c in enumerate(self.capsules) if c.body == p.a]
            ib = [i for i, c in enumerate(self.capsules) if c.body == p.b]
            if p.a == base_body or p.b == base_body:
                self.rows += [CapsulePair(k, i, -1) for i in (ib if p.a == base_body else ia)]
            else:
                self.rows += [CapsulePair(k, i, j) for i in ia for j in ib]
        self.lipschitz = cmodel.pair_lipschitz[:, self.driven]
        self.joints = sorted({c.joint for c in self.capsules})
        self.frames = {j: self._frame_function(j) for j in self.joints}
        self.distance = {kind: self._distance_function(kind) for kind in ("pp", "ps", "ss", "bp", "bs")}

    # ------------------------------------------------------------- functions
    def _frame_function(self, joint: int) -> ca.Function:
        """q (m) -> [vec(R) (9); p (3)] of a body's joint frame in the base box's frame."""
        sym = self.robot.sym
        qa = ca.SX.sym("q", len(self.driven))
        R = self.box_rot.T @ sym.joint_rot[joint]
        p = self.box_rot.T @ (sym.joint_origin[joint] - ca.DM(self.box_center))
        f = ca.Function("f", [sym.q], [ca.vertcat(ca.vec(R), p)])
        return ca.Function(f"cl_frame_{self.cmodel.body_name[joint]}", [qa], [f(embed(self.q_hold, self.driven, qa))])

    def _endpoints(self, c: int, F):
        """Endpoints of capsule c (3 or 6 rows, N) from its body's frame values F (12, N), SX or numpy."""
        cap = self.capsules[c]
        pts = (cap.a,) if cap.is_point else (cap.a, cap.b)
        out = []
        for pt in pts:
            rows = [sum(F[3 * k + i, :] * float(pt[k]) for k in range(3)) + F[9 + i, :] for i in range(3)]
            out.extend(rows)
        return ca.vertcat(*out) if not isinstance(F, np.ndarray) else np.vstack(out)

    def _distance_function(self, kind: str) -> ca.Function:
        """The distance of one row kind, its input the endpoints (3 per point, 6 per segment)."""
        if kind[0] == "b":
            n = 3 if kind[1] == "p" else 6
            x = ca.SX.sym("x", n)
            a, b = (x[:3], x[:3]) if n == 3 else (x[:3], x[3:])
            return ca.Function(f"cl_{kind}", [x], [box_distance_bound(a, b, self.box_half)])
        n1, n2 = (3 if k == "p" else 6 for k in kind)
        x = ca.SX.sym("x", n1 + n2)
        p1, q1 = (x[:3], x[:3]) if n1 == 3 else (x[:3], x[3:6])
        p2, q2 = (x[n1 : n1 + 3], x[n1 : n1 + 3]) if n2 == 3 else (x[n1 : n1 + 3], x[n1 + 3 :])
        return ca.Function(f"cl_{kind}", [x], [segment_distance(p1, q1, p2, q2, n1 == 3, n2 == 3)])

    def row_kind(self, row: CapsulePair) -> str:
        ci = self.capsules[row.i]
        if row.j < 0:
            return "bp" if ci.is_point else "bs"
        cj = self.capsules[row.j]
        kinds = "".join("p" if c.is_point else "s" for c in (ci, cj))
        return "ps" if kinds == "sp" else kinds

    def _ordered(self, row: CapsulePair) -> tuple[int, ...]:
        """Capsule indices in the order the row's distance function takes them."""
        if row.j < 0:
            return (row.i,)
        ci = self.capsules[row.i]
        return (row.j, row.i) if (not ci.is_point and self.capsules[row.j].is_point) else (row.i, row.j)

    def required(self, row: CapsulePair) -> float:
        """Smallest allowed distance of the row's capsule axes [m]."""
        r = self.capsules[row.i].radius + (self.capsules[row.j].radius if row.j >= 0 else 0.0)
        return r + self.clearance_m + CONTACT_MARGIN_M

    # --------------------------------------------------------------- numerics
    def travel_margin(self, pair: int, V, H):
        """Margin (1, N - 1) [m] of the intervals between consecutive points.

        Half the pair's Lipschitz bound times the joint travel over the interval, the
        travel estimated by the trapezoidal rule on |qdot| (exact to second order):
        on an interval, d(t) >= (d_k + d_k+1) / 2 - L . travel / 2. V (m, N), H (1, N)
        the spacing to the next point (0 where the next point is the same configuration).
        """
        if isinstance(V, np.ndarray):
            absV = np.sqrt(V**2 + RATE_SMOOTHING**2)
            return (self.lipschitz[pair] @ (absV[:, :-1] + absV[:, 1:])) * H[:-1] / 4
        absV = ca.sqrt(V**2 + RATE_SMOOTHING**2)
        return (ca.DM(self.lipschitz[pair]).T @ (absV[:, :-1] + absV[:, 1:])) * H[:, :-1] / 4

    def slack(self, Q: np.ndarray, V: np.ndarray, H: np.ndarray) -> np.ndarray:
        """Per row and point (rows, N): the smallest of the point's clearance slack and the
        interval slacks on either side [m] (see :meth:`travel_margin`)."""
        N = Q.shape[1]
        frames = {j: np.array(f.map(N)(Q)) for j, f in self.frames.items()}
        pts = [self._endpoints(c, frames[cap.joint]) for c, cap in enumerate(self.capsules)]
        out = np.empty((len(self.rows), N))
        for r, row in enumerate(self.rows):
            x = np.vstack([pts[c] for c in self._ordered(row)])
            sk = np.array(self.distance[self.row_kind(row)].map(N)(x)).ravel() - self.required(row)
            iv = (sk[:-1] + sk[1:]) / 2 - self.travel_margin(row.pair, V, H)
            out[r] = np.minimum(sk, np.minimum(np.r_[iv, np.inf], np.r_[np.inf, iv]))
        return out

    def screen(self, slack: np.ndarray, check_m: float) -> frozenset:
        """(row, point) pairs to put in the NLP.

        Every point has the base's rows (an optimiser that finds the hand's way into the
        base from a far warm start is what they are for); a link pair's rows enter where
        their slack is below ``check_m``. Within a body pair, only the capsule pairs within
        ``SCREEN_BAND_M`` of its closest one.
        """
        pair_of = np.array([row.pair for row in self.rows])
        box = np.array([row.kind == "box" for row in self.rows])
        keep = (slack < check_m) | box[:, None]
        for p in np.unique(pair_of):
            idx = pair_of == p
            keep[idx] &= slack[idx] <= slack[idx].min(axis=0) + SCREEN_BAND_M
        return frozenset(zip(*(a.tolist() for a in np.nonzero(keep))))

    def point_functions(self) -> dict:
        funs = {f"cl_frame_{j}": compile_point(f) for j, f in self.frames.items()}
        return funs | {f"cl_{k}": compile_point(f) for k, f in self.distance.items()}

    def add_rows(self, nlp: NLPProblem, Q, V, H, active, guess: tuple, relax) -> None:
        """Clearance rows at the points Q, V (SX (m, N)), H (SX (1, N)) of :meth:`travel_margin`.

        active : (row, point) index pairs (rows index :attr:`rows`, points the columns of Q);
            each also brings the next point, so that the interval between them is covered
        guess : the initial values of (Q, V, H) (numpy)
        relax : an NLP parameter: each row is relaxed by ``relax`` times its violation at
            the guess (1 for a first solve that starts feasible, 0 for the plan)

        Each body frame the rows need is a variable (12 per point) tied to its compiled
        function; the capsule endpoints are then linear in the variables. Per body pair
        there is one row per point (the clearance) and one per interval (the clearance
        less the travel margin), each a smooth minimum over the pair's capsules.
        """
        N = Q.shape[1]
        guess_Q, guess_V, guess_H = guess
        by_row: dict[int, set] = {}
        for r, k in active:
            by_row.setdefault(r, set()).update({k, min(k + 1, N - 1)})
        if not by_row:
            return
        cols: dict[int, set] = {}
        for r, ks in by_row.items():
            for c in self._ordered(self.rows[r]):
                cols.setdefault(self.capsules[c].joint, set()).update(ks)
        frames, guess_frames = {}, {}
        for j, ks in cols.items():
            ks = sorted(ks)
            guess_frames[j] = np.zeros((12, N))
            guess_frames[j][:, ks] = np.array(self.frames[j].map(len(ks))(guess_Q[:, ks]))
            F = ca.SX.sym(f"cl_F{j}", 12, len(ks))
            nlp.var(F, guess_frames[j][:, ks], -np.inf, np.inf)
            nlp.con(F - nlp.point_at(Q[:, ks], f"cl_frame_{j}"))
            frames[j] = (F, {k: i for i, k in enumerate(ks)})
        ends = {}  # per capsule, its endpoints at its body's frame points (built once)
        for c in sorted({c for r in by_row for c in self._ordered(self.rows[r])}):
            ends[c] = self._endpoints(c, frames[self.capsules[c].joint][0])
        points: dict[int, dict[int, list]] = {}  # body pair -> point -> capsule slacks (SX, value)
        spans: dict[int, dict[int, list]] = {}  # body pair -> interval -> capsule mean slacks
        for r, ks in by_row.items():
            row, ks = self.rows[r], sorted(ks)
            pts, vals = [], []
            for c in self._ordered(row):
                index = frames[self.capsules[c].joint][1]
                pts.append(ends[c][:, [index[k] for k in ks]])
                vals.append(self._endpoints(c, guess_frames[self.capsules[c].joint][:, ks]))
            kind = f"cl_{self.row_kind(row)}"
            d = nlp.point_at(ca.vertcat(*pts), kind) - self.required(row)
            dv = np.array(self.distance[self.row_kind(row)].map(len(ks))(np.vstack(vals))).ravel()
            at = {k: (d[0, i], dv[i] - self.required(row)) for i, k in enumerate(ks)}
            for k in ks:
                points.setdefault(row.pair, {}).setdefault(k, []).append(at[k])
                if k + 1 in at:
                    mean = ((at[k][0] + at[k + 1][0]) / 2, (at[k][1] + at[k + 1][1]) / 2)
                    spans.setdefault(row.pair, {}).setdefault(k, []).append(mean)
        # smooth minima below the true ones: the nearly parallel capsule rows of one body
        # pair would otherwise make a degenerate active set
        rows, values = [], []
        for per in points.values():
            for items in per.values():
                rows.append(_soft_min([x for x, _ in items]))
                values.append(_soft_min_value([v for _, v in items]))
        for pair, per in spans.items():
            margin = self.travel_margin(pair, V, H)
            margin_value = self.travel_margin(pair, guess_V, guess_H)
            for k, items in per.items():
                rows.append(_soft_min([x for x, _ in items]) - margin[0, k])
                values.append(_soft_min_value([v for _, v in items]) - margin_value[k])
        offset = np.maximum(-np.array(values), 0.0) + RELAX_EXTRA_M
        nlp.con(ca.horzcat(*rows) + relax * ca.DM(offset).T, 0.0, np.inf)


def _soft_min_value(items) -> float:
    """:func:`_soft_min` of numbers."""
    x = np.array(items, dtype=float)
    if len(x) == 1:
        return float(x[0])
    low = x.min()
    return float(low - np.log(np.exp(-KS_RHO_PER_M * (x - low)).sum()) / KS_RHO_PER_M)


def _soft_min(items):
    """Kreisselmeier-Steinhauser minimum: <= min(items), within log(n) / KS_RHO_PER_M of it."""
    if len(items) == 1:
        return items[0]
    # shifted by the exact minimum: no overflow far inside an obstacle; the value and its
    # derivatives do not depend on the shift
    low = items[0]
    for x in items[1:]:
        low = ca.fmin(low, x)
    return low - ca.log(sum(ca.exp(-KS_RHO_PER_M * (x - low)) for x in items)) / KS_RHO_PER_M
