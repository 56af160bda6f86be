"""Collision clearance inside the NLP: conservative rows over the capsules of
:mod:`planner.planners.nlp.capsules`.

Between two evaluation points a distance can fall by at most its Lipschitz bound in q
(:attr:`planner.model.collision.CollisionModel.pair_lipschitz`) times the joint travel: on an
interval, ``d(t) >= (d_k + d_k+1) / 2 - L . travel / 2``, the travel estimated from the
rates at both points (:meth:`ClearanceModel.travel_margin`). Each interval gets that
row as well as its points.

The checked pairs are the validity check's, less those that keep the clearance at every
configuration within the joint limits (certified by coal on a grid with the Lipschitz
bound, :meth:`planner.model.collision.CollisionModel.always_clear`: on ets7-7dof link1-link3,
whose distance does not change, and three more); a body pair's clearance is a smooth minimum
(Kreisselmeier-Steinhauser, below the true one) over its capsule pairs, all of it (the
kinematics, the distances, the minimum) one compiled function of q, so that the NLP sees
a few rows per point that depend on that point's q alone; every pair has its rows at every
point and interval.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from planner.model.collision import ROOT_JOINT, CollisionModel
from planner.planners.nlp.capsules import BaseShape, element_capsules, segment_distance, slab_distance_bound
from planner.planners.nlp.problem import NLPProblem, PointSpec, compile_points
from planner.planners.nlp.reactionless import embed

CONTACT_MARGIN_M = 5e-4  # [m] asked beyond the clearance: IPOPT meets rows to its tolerance only
RATE_SMOOTHING = 0.01  # [rad/s] smooth |qdot| in the margin (sqrt(v^2 + eps^2) >= |v|)
KS_RHO_PER_M = 500.0  # [1/m] soft minimum over a body pair's capsule rows (log(4)/500 = 3 mm below the min)
RELAX_EXTRA_M = 1e-3  # [m] a relaxed row starts this far inside its bound
KIND_ORDER = "psc"  # a capsule pair's kind letters in this order: point, segment, flat-ended cylinder
ENTRIES = {"p": 3, "s": 6, "c": 9}  # endpoint-function entries per kind letter (a cylinder's: + radius, half length)


@dataclass(frozen=True)
class CapsulePair:
    """Capsules i, j (indices into ClearanceModel.capsules) of one body pair, or j = -1 for the base box."""

    pair: int  # index into CollisionModel.pairs
    i: int
    j: int


class ClearanceModel:
    """The NLP's collision geometry of a robot over the driven joints (see the module docstring).

    Its rows are the validity check's body pairs (:attr:`pairs`, indices into
    ``cmodel.pairs``); the clearance of a row at a configuration is the smooth minimum,
    over the row's capsule pairs, of their axis distance less the required one, a
    compiled point function of q (:attr:`function`).
    """

    def __init__(
        self,
        robot,
        cmodel: CollisionModel,
        driven: np.ndarray,
        q_hold: np.ndarray,
        clearance_m: float,
        bounds: tuple[np.ndarray, np.ndarray] | None = None,
        rate_smoothing: float = RATE_SMOOTHING,
        flat_ends: bool = False,
        tight_base: bool = False,
    ):
        """``bounds``: the arm's joint angle limits (lower, upper) (n,) [rad]; given, a pair that
        keeps the clearance at every configuration within them (the held joints at
        ``q_hold``) gets no rows (:meth:`CollisionModel.always_clear`, :attr:`certified`).
        ``rate_smoothing`` [rad/s]: eps of the margins' smooth |qdot| (:meth:`travel_margins`).
        ``flat_ends``: the arm's cylinders also bound distances by their end planes
        (:func:`planner.planners.nlp.capsules.slab_distance_bound`). ``tight_base``: a base
        box's bound by :func:`planner.planners.nlp.capsules.box_distance_bound_tight`."""
        self.rate_smoothing = float(rate_smoothing)
        self.flat_ends, self.tight_base = bool(flat_ends), bool(tight_base)
        self.robot, self.cmodel, self.driven, self.q_hold = robot, cmodel, np.asarray(driven), q_hold
        self.clearance_m = float(clearance_m)
        arm = set(robot.arm_ids)
        objs = cmodel.geom.geometryObjects
        self.capsules = [
            c for go in objs if go.parentJoint in arm for c in element_capsules(cmodel.body_name[go.parentJoint], go)
        ]
        self.base = BaseShape.of(robot, [go for go in objs if go.parentJoint == ROOT_JOINT])
        base_body = cmodel.body_name[ROOT_JOINT]
        self.certified = self._certified(bounds)
        self.capsule_pairs: list[CapsulePair] = []
        for k, p in enumerate(cmodel.pairs):
            if k in self.certified:
                continue
            ia = [i for i, c in enumerate(self.capsules) if c.body == p.a]
            ib = [i for i, c in enumerate(self.capsules) if c.body == p.b]
            if p.a == base_body or p.b == base_body:
                self.capsule_pairs += [CapsulePair(k, i, -1) for i in (ib if p.a == base_body else ia)]
            else:
                self.capsule_pairs += [CapsulePair(k, i, j) for i in ia for j in ib]
        self.pairs = sorted({cp.pair for cp in self.capsule_pairs})
        self.is_base = np.array([base_body in (cmodel.pairs[k].a, cmodel.pairs[k].b) for k in self.pairs])
        self.lipschitz = cmodel.pair_lipschitz[np.ix_(self.pairs, self.driven)]
        self.function = self._clearance_function()

    def _certified(self, bounds) -> tuple[int, ...]:
        """Pairs (indices into ``cmodel.pairs``) clear at every configuration within ``bounds``."""
        if bounds is None:
            return ()
        held = np.setdiff1d(np.arange(self.robot.n), self.driven)
        lower, upper = (np.array(b, dtype=float) for b in bounds)
        lower[held] = upper[held] = self.q_hold[held]
        return tuple(
            k for k in range(len(self.cmodel.pairs)) if self.cmodel.always_clear(k, lower, upper, self.clearance_m)
        )

    # ------------------------------------------------------------- functions
    def _endpoint_function(self) -> tuple[ca.Function, dict]:
        """q (m,) -> every capsule's endpoints in the base element's frame (SX), and per capsule
        the indices of its endpoint coordinates (3 for a point, 6 for a segment)."""
        sym = self.robot.sym
        qa = ca.SX.sym("q", len(self.driven))
        joints = sorted({c.joint for c in self.capsules})
        outs = []
        for j in joints:
            rot, center = self.base.rot, ca.DM(self.base.center)
            outs += [rot.T @ sym.joint_rot[j], rot.T @ (sym.joint_origin[j] - center)]
        values = ca.Function("fk", [sym.q], outs)(embed(self.q_hold, self.driven, qa))
        frames = {j: (values[2 * i], values[2 * i + 1]) for i, j in enumerate(joints)}
        ends, index = [], {}
        for c, cap in enumerate(self.capsules):
            R, p = frames[cap.joint]
            pts = (cap.a,) if cap.is_point else (cap.a, cap.b)
            index[c] = list(range(3 * len(ends), 3 * (len(ends) + len(pts))))
            ends += [R @ ca.DM(pt) + p for pt in pts]
            if self._flat(c):  # its radius and half length, as a constant entry after its ends
                index[c] += list(range(3 * len(ends), 3 * len(ends) + 3))
                ends.append(ca.DM([cap.radius, cap.half_length, 0.0]))
        return ca.Function("cl_endpoints", [qa], [ca.vertcat(*ends)]), index

    def _flat(self, c: int) -> bool:
        """Whether capsule ``c`` is a cylinder whose end planes bound distances (``flat_ends``)."""
        return self.flat_ends and self.capsules[c].flat

    def _letter(self, c: int) -> str:
        """A capsule's kind letter: 'p' a point, 's' a segment, 'c' a flat-ended cylinder."""
        return "p" if self.capsules[c].is_point else "c" if self._flat(c) else "s"

    def _kind(self, cp: CapsulePair) -> tuple[str, tuple[int, ...]]:
        """The distance kind of a capsule pair ('bp', 'bs'; 'pp', 'ps', 'pc', 'ss', 'sc', 'cc')
        and its capsules in that order."""
        if cp.j < 0:
            return ("bp" if self.capsules[cp.i].is_point else "bs"), (cp.i,)
        order = tuple(sorted((cp.i, cp.j), key=lambda c: KIND_ORDER.index(self._letter(c))))
        return "".join(self._letter(c) for c in order), order

    def _distance_function(self, kind: str) -> ca.Function:
        """The axis distance of one kind, its input the endpoints (3 per point, 6 per segment)."""
        if kind[0] == "b":
            n = 3 if kind[1] == "p" else 6
            x = ca.SX.sym("x", n)
            bound = self.base.distance_bound(x[:3], x[n - 3 :], n == 3, self.tight_base)
            return ca.Function(f"cl_{kind}", [x], [bound])
        n1, n2 = (ENTRIES[k] for k in kind)
        x = ca.SX.sym("x", n1 + n2)
        ends = [
            (x[:3], x[3:6] if kind[0] != "p" else x[:3]),
            (x[n1 : n1 + 3], x[n1 + 3 : n1 + 6] if kind[1] != "p" else x[n1 : n1 + 3]),
        ]
        (p1, q1), (p2, q2) = ends
        d = segment_distance(p1, q1, p2, q2, kind[0] == "p", kind[1] == "p")
        for own, other, start in ((1, 0, n1), (0, 1, 0)):
            if kind[own] == "c":  # the other capsule against this cylinder's slab, less its radius
                c1, c2 = ends[own]
                r, h = x[start + 6], x[start + 7]
                d = ca.fmax(d, slab_distance_bound(*ends[other], c1, c2, h) + r)
        return ca.Function(f"cl_{kind}", [x], [d])

    def _clearance_function(self) -> ca.Function:
        """q (m,) -> clearance (rows,) [m]: per body pair, the soft minimum of its capsule pairs' slack.

        An MX graph of three small SX functions (the endpoints, one distance per kind
        mapped over its capsule pairs, the soft minima), so that its derivatives, which
        CasADi builds through the calls, stay small: the same function as one SX graph
        has a Hessian of about 850k nodes (minutes to compile).
        """
        endpoints, index = self._endpoint_function()
        q = ca.MX.sym("q", len(self.driven))
        E = endpoints(q)
        groups: dict[str, list] = {}
        for r, cp in enumerate(self.capsule_pairs):
            kind, order = self._kind(cp)
            width = ENTRIES[kind[1]] if kind[0] == "b" else None  # the base's: ends only
            groups.setdefault(kind, []).append((r, sum((index[c][:width] for c in order), [])))
        slack = [None] * len(self.capsule_pairs)
        for kind, items in groups.items():
            n = len(items[0][1])
            X = ca.reshape(E[sum((ix for _, ix in items), [])], n, len(items))
            D = self._distance_function(kind).map(len(items))(X)
            for k, (r, _) in enumerate(items):
                slack[r] = D[0, k] - self.required(self.capsule_pairs[r])
        d = ca.SX.sym("d", len(slack))
        mins = [_soft_min([d[r] for r, cp in enumerate(self.capsule_pairs) if cp.pair == k]) for k in self.pairs]
        soft = ca.Function("cl_soft_min", [d], [ca.vertcat(*mins)])
        return ca.Function("cl_clearance", [q], [soft(ca.vertcat(*slack))])

    def required(self, cp: CapsulePair) -> float:
        """Smallest allowed distance of a capsule pair's axes [m]."""
        r = self.capsules[cp.i].radius + (self.capsules[cp.j].radius if cp.j >= 0 else 0.0)
        return r + self.clearance_m + CONTACT_MARGIN_M

    # --------------------------------------------------------------- numerics
    def travel_margins(self, V, H):
        """Margins (rows, N - 1) [m] of the intervals between consecutive points.

        Half each row's Lipschitz bound times the joint travel over the interval, the
        travel estimated by the trapezoidal rule on |qdot| (exact to second order):
        on an interval, d(t) >= (d_k + d_k+1) / 2 - L . travel / 2 (for each capsule
        pair, hence for their minimum). V (m, N), H (1, N) the spacing to the next point
        (0 where the next point is the same configuration); SX or numpy. The smooth |qdot|
        adds L eps H / 2 per joint even at rest (eps = ``rate_smoothing``): on long steps
        a small eps keeps that from eating the clearance.
        """
        eps2 = self.rate_smoothing**2
        if isinstance(V, np.ndarray):
            absV = np.sqrt(V**2 + eps2)
            return (self.lipschitz @ (absV[:, :-1] + absV[:, 1:])) * np.ravel(H)[:-1] / 4
        absV = ca.sqrt(V**2 + eps2)
        return (
            ca.mtimes(ca.DM(self.lipschitz), absV[:, :-1] + absV[:, 1:]) * ca.repmat(H[:, :-1], len(self.pairs), 1) / 4
        )

    def clearance(self, Q: np.ndarray) -> np.ndarray:
        """The rows' clearance (rows, N) [m] at configurations Q (m, N)."""
        return np.array(self.function.map(Q.shape[1])(Q))

    def point_specs(self) -> dict:
        """The clearance point function to compile ({name: PointSpec})."""
        # -O2: the Hessian (loops over mapped calls) runs 1.6x faster than at -O1, for
        # the same compile time (measured 52 ms against 85 ms at 150 points)
        return {"cl_clearance": PointSpec(self.function, ("-O2",))}

    def point_functions(self) -> dict:
        """The clearance point function compiled ({name: PointFunctions})."""
        return compile_points(self.point_specs())

    def add_rows(self, nlp: NLPProblem, Q, V, H, guess: tuple, relax) -> int:
        """Every row's clearance constraints at the points Q, V (SX (m, N)), H (SX (1, N)) of
        :meth:`travel_margins`: one per point and one per interval (the mean less the travel
        margin). Returns how many.

        guess : the initial values of (Q, V, H) (numpy)
        relax : an NLP parameter: each row is relaxed by ``relax`` times its violation at
            the guess (1 for a first solve that starts feasible, 0 for the plan)

        One compiled call per point gives every row there; all rows are in from the start,
        since a point's rows cost the KKT system little beside its q, and a solve that
        starts without a pair's rows moves through it (rows added after a solve cost
        a second and third solve on ptp-3phase).
        """
        guess_Q, guess_V, guess_H = guess
        D = nlp.point_at(Q, "cl_clearance")
        Dv = self.clearance(guess_Q)
        # the rates' smooth |.| once for every row (in the SX graph of every derivative)
        margin, margin_value = self.travel_margins(V, H), self.travel_margins(guess_V, guess_H)
        count = 0
        for r, k in enumerate(self.pairs):
            pair = self.cmodel.pairs[k]
            for expr, value, where in (
                (D[r, :], Dv[r], "points"),
                (
                    (D[r, :-1] + D[r, 1:]) / 2 - margin[r, :],
                    (Dv[r, :-1] + Dv[r, 1:]) / 2 - margin_value[r],
                    "intervals",
                ),
            ):
                offset = np.maximum(-np.asarray(value).ravel(), 0.0) + RELAX_EXTRA_M
                nlp.con(expr + relax * ca.DM(offset).T, 0.0, np.inf, label=f"clearance {pair.a}-{pair.b} ({where})")
                count += expr.numel()
        return count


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
