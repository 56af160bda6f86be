"""Collision geometry of a robot: the URDF's ``<collision>`` elements, coal distances.

The checked pairs are defined here, once (SPEC "Physical validity"): every arm body
against the base, except the bodies mounted on the base, and every pair of arm bodies
that are not parent and child. A problem may exclude pairs (``[limits] exclude_pairs``).
Wheels sit inside the base and are not checked. Distances depend on the arm angles only
(the base is the reference body), so the base pose is left at identity.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import coal
import numpy as np
import pinocchio as pin

from planner.errors import PlannerError
from planner.model.momentum import motion_axis

ROOT_JOINT = 1  # Pinocchio joint id of the free-flyer: the base body
GJK_TOLERANCE = 1e-10  # [m] GJK stopping tolerance (separated shapes)
DISTANCE_SANITY_M = 1e6  # a distance beyond this is a failed query, not geometry
EPA_TOLERANCE = 1e-6  # [m] EPA tolerance (penetration depth): tighter, EPA fails and returns -DBL_MAX


@dataclass(frozen=True)
class Pair:
    """One checked pair of bodies (link names) and the geometry pairs that make it up."""

    a: str
    b: str
    geometry_pairs: tuple[int, ...]


def configurations(robot, Q: np.ndarray, Phi: np.ndarray | None = None) -> np.ndarray:
    """Pinocchio configurations (N, nq) for arm angles Q (N, n) and wheel angles Phi (N, nr).

    The base at the origin with identity attitude; continuous joints as (cos, sin).
    """
    Q = np.atleast_2d(np.asarray(Q, dtype=float))
    out = np.tile(pin.neutral(robot.model), (len(Q), 1))
    cols = [(robot.arm_ids, Q)]
    if Phi is not None and robot.nr:
        cols.append((robot.wheel_ids, np.atleast_2d(Phi)))
    for ids, vals in cols:
        for k, jid in enumerate(ids):
            jm = robot.model.joints[jid]
            if jm.nq == 2:
                out[:, jm.idx_q] = np.cos(vals[:, k])
                out[:, jm.idx_q + 1] = np.sin(vals[:, k])
            else:
                out[:, jm.idx_q] = vals[:, k]
    return out


def _off_axis(point: np.ndarray, axis: np.ndarray) -> float:
    """Distance [m] of ``point`` from the line through the origin along the unit ``axis``."""
    return float(np.linalg.norm(point - (point @ axis) * axis))


def _checked(d: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Distances ``d`` [m] of one configuration ``q``; a failed coal query (beyond
    DISTANCE_SANITY_M) is an error, not a clearance."""
    if not np.all(np.abs(d) < DISTANCE_SANITY_M):
        raise PlannerError(f"coal returned a distance of {d[np.abs(d) >= DISTANCE_SANITY_M][0]:.3g} m at q = {q}")
    return d


CERTIFY_BUDGET = 5000  # grid nodes per pair for always_clear (about 1 ms of coal each)


class CollisionModel:
    """The robot's collision geometry, checked pairs and per-pair Lipschitz bounds in q.

    Parameters
    ----------
    robot : planner.model.robot.Robot
    exclude_pairs : sequence of (str, str)
        Link pairs left out (either order).
    """

    def __init__(self, robot, exclude_pairs=()):
        self.robot = robot
        self.model = robot.model
        self.data = self.model.createData()
        try:
            self.geom = pin.buildGeomFromUrdf(self.model, str(robot.urdf), pin.GeometryType.COLLISION)
        except (RuntimeError, ValueError) as exc:
            raise PlannerError(f"{robot.urdf}: cannot read collision geometry: {str(exc).strip()[:200]}") from None
        self.body_name = {j: self._link_of_joint(j) for j in range(1, self.model.njoints)}
        arm = set(robot.arm_ids)
        by_body: dict[int, list[int]] = {}
        for gi, go in enumerate(self.geom.geometryObjects):
            if go.parentJoint == ROOT_JOINT or go.parentJoint in arm:
                by_body.setdefault(go.parentJoint, []).append(gi)
        # the base and arm bodies without a collision element: the check cannot see them
        self.bare = [self.body_name[j] for j in (ROOT_JOINT, *robot.arm_ids) if j not in by_body]
        excluded = {frozenset(p) for p in exclude_pairs}
        self.pairs: list[Pair] = []
        for ja, jb in self._body_pairs(sorted(by_body), arm):
            names = (self.body_name[ja], self.body_name[jb])
            if frozenset(names) in excluded:
                continue
            gps = []
            for ga in by_body[ja]:
                for gb in by_body[jb]:
                    self.geom.addCollisionPair(pin.CollisionPair(ga, gb))
                    gps.append(len(self.geom.collisionPairs) - 1)
            self.pairs.append(Pair(*names, tuple(gps)))
        self.gdata = pin.GeometryData(self.geom)
        for req in self.gdata.distanceRequests:
            # no warm start from the previous call, tight tolerances: a distance depends on
            # its configuration alone (with GJK's cached guess and default 1e-6 tolerance
            # the same configuration gave values up to 6e-7 m apart, by evaluation order)
            req.gjk_initial_guess = coal.GJKInitialGuess.DefaultGuess
            with warnings.catch_warnings():  # deprecated in coal 3, still what turns the cache off
                warnings.simplefilter("ignore", DeprecationWarning)
                req.enable_cached_gjk_guess = False
            req.gjk_tolerance = GJK_TOLERANCE
            req.epa_tolerance = EPA_TOLERANCE
        reach = {jid: self._reach(gis) for jid, gis in by_body.items()}
        ids = {self.body_name[j]: j for j in by_body}
        self.pair_lipschitz = np.array([self._pair_lipschitz(reach, ids[p.a], ids[p.b]) for p in self.pairs])
        self.pair_lipschitz = self.pair_lipschitz.reshape(len(self.pairs), robot.n)

    def _link_of_joint(self, jid: int) -> str:
        for f in self.model.frames:
            if f.parentJoint == jid and f.type == pin.FrameType.BODY:
                return f.name
        return self.model.names[jid]

    def _body_pairs(self, bodies, arm):
        parents = self.model.parents
        for i, ja in enumerate(bodies):
            for jb in bodies[i + 1 :]:
                if ja == ROOT_JOINT and parents[jb] == ROOT_JOINT:
                    continue  # the link mounted on the base
                if parents[jb] == ja or parents[ja] == jb:
                    continue  # adjacent arm links share a joint housing
                if ja == ROOT_JOINT or (ja in arm and jb in arm):
                    yield ja, jb

    def _chain(self, jid: int) -> list[int]:
        """Joint ids from ``jid`` up to (not including) the root body's joint."""
        out = []
        while jid > ROOT_JOINT:
            out.append(jid)
            jid = self.model.parents[jid]
        return out

    def _reach(self, gis) -> dict[int, float]:
        """Per ancestor joint k of a body: how far the body's geometry moves per unit of q_k.

        A rotation by dq about k's axis moves a point at distance rho from that axis by
        rho |dq|. For the body's own joint rho is the geometry's distance from the axis
        (fixed in the joint frame: a link turning about its own axis barely moves). For
        an ancestor k, the geometry lies within r of the origin of k's child joint c on
        the chain (r configuration independent: the geometry's offset and bounding radius
        plus the joint offsets down the chain), and that origin is fixed in k's frame, so
        rho <= (distance of c's origin from k's axis) + r. A prismatic joint moves every
        point by |dq|.
        """
        own = self.geom.geometryObjects[gis[0]].parentJoint
        if own <= ROOT_JOINT:  # the base: no joint moves it
            return {}
        kind, axis = motion_axis(self.model, own)
        r, rho = 0.0, 0.0
        for gi in gis:
            go = self.geom.geometryObjects[gi]
            go.geometry.computeLocalAABB()
            local = go.placement.act(np.asarray(go.geometry.aabb_center, dtype=float))
            radius = go.geometry.aabb_radius
            r = max(r, float(np.linalg.norm(local)) + radius)
            rho = max(rho, _off_axis(local, axis) + radius)
        chain = self._chain(own)
        out = {own: 1.0 if kind == "prismatic" else rho}
        for child, j in zip(chain, chain[1:]):
            kind, axis = motion_axis(self.model, j)
            offset = np.asarray(self.model.jointPlacements[child].translation, dtype=float)
            out[j] = 1.0 if kind == "prismatic" else _off_axis(offset, axis) + r
            r += float(np.linalg.norm(offset))
        return out

    def _pair_lipschitz(self, reach, ja: int, jb: int) -> np.ndarray:
        """L (n,): |d(q) - d(q')| <= sum_k L_k |q_k - q'_k| for the pair's distance.

        Only the joints between the two bodies move one relative to the other; a rotation
        by dq about joint k moves a point at distance r from k's origin by at most r |dq|.
        """
        common = set(self._chain(ja)) & set(self._chain(jb))
        L = np.zeros(self.robot.n)
        col = {jid: k for k, jid in enumerate(self.robot.arm_ids)}
        for body in (ja, jb):
            for j, r in reach.get(body, {}).items():
                if j not in common and j in col:
                    L[col[j]] += r
        return L

    def pair_distances(self, Q: np.ndarray) -> np.ndarray:
        """Smallest distance of each checked pair (N, npairs) [m] at arm angles Q (N, n)."""
        out = np.empty((len(Q), len(self.pairs)))
        if not self.pairs:
            return out
        # each pair's geometry pairs side by side: one minimum.reduceat per sample
        order = np.concatenate([list(p.geometry_pairs) for p in self.pairs]).astype(int)
        starts = np.cumsum([0] + [len(p.geometry_pairs) for p in self.pairs[:-1]])
        for i, x in enumerate(configurations(self.robot, Q)):
            pin.computeDistances(self.model, self.data, self.geom, self.gdata, x)
            d = _checked(np.array([r.min_distance for r in self.gdata.distanceResults]), Q[i])
            out[i] = np.minimum.reduceat(d[order], starts)
        return out

    def single_pair_distances(self, k: int, Q: np.ndarray) -> np.ndarray:
        """Distance (N,) [m] of pair ``k`` alone at arm angles Q (N, n)."""
        out = np.empty(len(Q))
        for i, x in enumerate(configurations(self.robot, Q)):
            pin.updateGeometryPlacements(self.model, self.data, self.geom, self.gdata, x)
            d = [pin.computeDistance(self.geom, self.gdata, g).min_distance for g in self.pairs[k].geometry_pairs]
            out[i] = _checked(np.array(d), Q[i]).min()
        return out

    def always_clear(self, k: int, lower, upper, clearance: float, budget: int = CERTIFY_BUDGET) -> bool:
        """Whether pair ``k`` keeps ``clearance`` [m] at every configuration within [lower, upper] (n,) [rad].

        Only the joints between the pair's bodies (``pair_lipschitz`` non-zero) move one
        relative to the other. On a grid over their ranges with spacings delta_j, every
        configuration lies within delta_j / 2 of a node in each of them, so its distance is
        at least the node's less sum_j L_j delta_j / 2: the pair is certified when the
        smallest node distance less that loss still reaches ``clearance``. Grids are
        refined (doubling) up to ``budget`` nodes; False when that does not certify it
        (or a node is closer than ``clearance``).
        """
        L = self.pair_lipschitz[k]
        lower, upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
        if not np.all(np.isfinite(lower[L > 0]) & np.isfinite(upper[L > 0])):
            return False
        joints = np.flatnonzero((L > 0) & (upper > lower))  # a joint held at one angle needs no grid
        lo, hi = lower[joints], upper[joints]
        nodes = 5
        while nodes ** len(joints) <= budget:
            Q = np.tile(lower, (nodes ** len(joints), 1))
            if len(joints):
                axes = [np.linspace(a, b, nodes) for a, b in zip(lo, hi)]
                Q[:, joints] = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(joints))
            dmin = float(self.single_pair_distances(k, Q).min())
            loss = float(L[joints] @ ((hi - lo) / (nodes - 1))) / 2
            if dmin < clearance:
                return False
            if dmin - loss >= clearance:
                return True
            # the old nodes stay nodes of every finer grid, so its minimum is at most dmin:
            # if the finest grid within the budget loses too much even from dmin, stop here
            finest = nodes
            while (2 * finest - 1) ** len(joints) <= budget:
                finest = 2 * finest - 1
            if dmin - loss * (nodes - 1) / (finest - 1) < clearance:
                return False
            nodes = 2 * nodes - 1
        return False

    def clearance(self, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per sample (N,) the smallest clearance [m] and the index of its pair in ``pairs``."""
        if not self.pairs:
            return np.full(len(Q), np.inf), np.zeros(len(Q), dtype=int)
        dist = self.pair_distances(np.atleast_2d(Q))
        return dist.min(axis=1), dist.argmin(axis=1)
