"""The NLP's collision geometry: capsules around the URDF's collision elements, the base's
shape, and smooth distances between them that never exceed the true ones.

Every collision element of an arm body becomes a capsule that contains it (a cylinder:
its axis and radius; a sphere: a point and its radius; a box: a grid of capsules
along its longest side, each containing a cell of the cross-section), so a capsule
distance never exceeds the distance of the geometry the validity check measures with
coal. The base keeps its faces. A box: the lower bound of a segment's distance to it is
``max_i (min over the segment of |x_i|) - h_i`` (the max of the per-axis minima is below
the minimum of the max), with smooth absolute values placed so that the bound stays
conservative. A cylinder (radius R, half-height h along its z): ``max(min over the segment
of the distance from the axis - R, min |z| - h)``, the first the exact distance from the
axis line to the segment, by the same argument. With ``[nlp] flat_ends``, an arm's
cylinder gets the same slab bound against every other capsule: the distance of two
elements is then at least the largest of their capsules' distance and each one's distance
to the other cylinder's slab less its radius, which removes most of the hemispherical caps'
excess where cylinders meet end to end.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import coal
import numpy as np

from planner.errors import PlannerError

ABS_SMOOTHING_M = 1e-3  # smooth |x| = sqrt(x^2 + eps^2) [m]
PARALLEL_TOL = 1e-9  # relative |d1 x d2|^2 below which two segments are treated as parallel
AXIS_EPS_M2 = 1e-12  # [m^2] regularises the closest point of a segment to the cylinder axis
BOX_CELLS = 2  # a box becomes BOX_CELLS x BOX_CELLS capsules along its longest side


@dataclass(frozen=True)
class Capsule:
    """A capsule of body ``body`` (link name): segment a-b in the joint frame, radius [m]."""

    body: str
    joint: int
    a: np.ndarray
    b: np.ndarray
    radius: float
    flat: bool = False  # a cylinder's: the element lies within the slab between its end planes

    @property
    def is_point(self) -> bool:
        return bool(np.allclose(self.a, self.b))

    @property
    def half_length(self) -> float:
        return float(np.linalg.norm(self.b - self.a)) / 2


def element_capsules(body: str, go) -> list[Capsule]:
    """Capsules containing one collision element (a box: a grid of ``BOX_CELLS``^2 along its longest side)."""
    geo, place = go.geometry, go.placement
    R, p = np.asarray(place.rotation), np.asarray(place.translation)
    if isinstance(geo, (coal.Cylinder, coal.Capsule)):
        half, r = float(geo.halfLength), float(geo.radius)
        flat = isinstance(geo, coal.Cylinder) and half > 0
        return [Capsule(body, go.parentJoint, p - R[:, 2] * half, p + R[:, 2] * half, r, flat)]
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


def _min_abs(za, zb):
    """A lower bound (smooth) of min |z| over a segment whose ends have z = za, zb."""
    return (_abs_lower(za) + _abs_lower(zb) - _abs_upper(za - zb)) / 2


def _axis_min_abs(a, b, i):
    """A lower bound (smooth) of min over segment a-b of |x_i|."""
    return _min_abs(a[i], b[i])


def slab_distance_bound(a, b, c1, c2, half_length: float):
    """A lower bound of the distance from segment a-b (a = b: a point) to the slab between
    the end planes of the cylinder with axis c1-c2 (SX (3,) each; ``half_length`` [m] its
    half length): min over the segment of |z| - half_length, z along the axis from its middle.
    A cylinder lies inside its slab, so this bounds the distance to the cylinder too."""
    u = (c2 - c1) / (2 * half_length)
    mid = (c1 + c2) / 2
    return _min_abs(ca.dot(a - mid, u), ca.dot(b - mid, u)) - half_length


def box_distance_bound(a, b, half):
    """A lower bound (smooth, conservative) of the distance from segment a-b to the box |x_i| <= half_i."""
    return ca.mmax(ca.vertcat(*[_axis_min_abs(a, b, i) - half[i] for i in range(3)]))


BOX_DIRECTIONS = (
    np.array([d for d in np.ndindex(3, 3, 3) if d != (1, 1, 1)], dtype=float) - 1.0
)  # the 26 face, edge and corner directions of a box (unnormalised)
BOX_PIECES = 4  # a segment is split into this many pieces against the base box (tight bound)


def _smooth_min(x, y):
    """A lower bound (smooth) of min(x, y)."""
    return (x + y - _abs_upper(x - y)) / 2


def box_distance_bound_tight(a, b, half, pieces: int = BOX_PIECES):
    """A tighter lower bound of the distance from segment a-b to the box |x_i| <= half_i:
    the segment in ``pieces`` pieces, each bounded by its separation along the box's 26 face,
    edge and corner normals n (min over the piece of n . p less the box's support h . |n|);
    the minimum over the pieces. Any direction separates a lower bound; the edge and
    corner normals recover most of what the faces' per-axis bound loses near edges and
    corners, and the pieces what it loses where the per-axis minima lie far apart; and
    never below :func:`box_distance_bound`."""
    out = None
    for k in range(pieces):
        p, q = a + (b - a) * (k / pieces), a + (b - a) * ((k + 1) / pieces)
        bounds = []
        for d in BOX_DIRECTIONS:
            n = d / np.linalg.norm(d)
            support = float(np.abs(n) @ np.asarray(half, dtype=float))
            bounds.append(_smooth_min(ca.dot(ca.DM(n), p), ca.dot(ca.DM(n), q)) - support)
        piece = ca.mmax(ca.vertcat(*bounds))
        out = piece if out is None else _smooth_min(out, piece)
    return ca.fmax(out, box_distance_bound(a, b, half))  # never below the faces' bound


def cylinder_distance_bound(a, b, radius: float, half_length: float, point: bool):
    """A lower bound (conservative) of the distance from segment a-b to the solid cylinder
    x^2 + y^2 <= radius^2, |z| <= half_length; ``point``: a = b is a sphere's centre."""
    u = a[:2]
    if point:
        return ca.fmax(_norm(u) - radius, _abs_lower(a[2]) - half_length)
    d = b[:2] - u
    # a segment along the axis projects to a point: the regularised t is then 0 (exact);
    # elsewhere it moves the closest point by < AXIS_EPS_M2 / |d|^2, below round-off
    t = _clamp(-ca.dot(u, d) / (ca.dot(d, d) + AXIS_EPS_M2))
    return ca.fmax(_norm(u + t * d) - radius, _axis_min_abs(a, b, 2) - half_length)


@dataclass(frozen=True)
class BaseShape:
    """The base's collision element in its own frame: a box (``half`` its half sides) or a
    cylinder along its z (``half`` = [radius, radius, half length]) [m]."""

    kind: str  # "box" or "cylinder"
    rot: np.ndarray  # (3, 3) element frame in the base frame
    center: np.ndarray  # (3,) [m]
    half: np.ndarray  # (3,) [m]

    @classmethod
    def of(cls, robot, objs) -> BaseShape:
        """The single box or cylinder of the base (an error naming the URDF otherwise)."""
        if len(objs) == 1 and isinstance(objs[0].geometry, (coal.Box, coal.Cylinder)):
            go, geo = objs[0], objs[0].geometry
            rot, center = np.asarray(go.placement.rotation), np.asarray(go.placement.translation)
            if isinstance(geo, coal.Box):
                return cls("box", rot, center, np.asarray(geo.halfSide, dtype=float))
            r = float(geo.radius)
            return cls("cylinder", rot, center, np.array([r, r, float(geo.halfLength)]))
        got = ", ".join(type(go.geometry).__name__ for go in objs) or "none"
        raise PlannerError(
            f"{robot.urdf.name}: the NLP's clearance needs the base as one box or one cylinder (got {got})"
        )

    def distance_bound(self, a, b, point: bool, tight: bool = False):
        """Conservative smooth lower bound of the distance from segment a-b (element frame) to
        the shape; ``tight``: a box's by :func:`box_distance_bound_tight`."""
        if self.kind == "box":
            if tight:
                return box_distance_bound_tight(a, b, self.half, 1 if point else BOX_PIECES)
            return box_distance_bound(a, b, self.half)
        return cylinder_distance_bound(a, b, self.half[0], self.half[2], point)
