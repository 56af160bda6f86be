"""Geometry and poses of a 3D view (:mod:`planner.view.scene`), computed with Pinocchio.

The drawn shapes are the URDF's ``<visual>`` primitives and meshes (Pinocchio's VISUAL
geometry model; a mesh file as coal reads it: STL, OBJ, DAE, ..., relative paths from the
URDF's directory, decimated by vertex clustering above :data:`MAX_MESH_TRIANGLES`) plus one
marker per reaction wheel. Per frame, forward kinematics and
``updateGeometryPlacements`` place every shape in the world frame, whose origin is the
system's centre of mass; poses are quantised to int16 for the page.
"""

from __future__ import annotations

import base64

import numpy as np
import pinocchio as pin

from planner.errors import PlannerError

FRAME_DT = 0.1  # [s] between frames whose poses are computed (the page interpolates between them)
MAX_FRAMES = 20_000  # the most frames a page holds: 2000 s at FRAME_DT
_INT16 = 32767
_MIN_POS_UNIT = 1e-4  # [m] finest position quantum (0.1 mm)
_WHEEL_MARKER = {"radius": 0.25, "length": 0.06}  # [m] drawn for wheels, which have no visual geometry
_DEFAULT_COLOR = (0.9, 0.9, 0.9, 1.0)  # Pinocchio's meshColor when the URDF gives no material
MAX_MESH_TRIANGLES = 4000  # per mesh on the page: what keeps a view of a meshed arm to a few MB
_CLUSTER_START = 64  # vertex-clustering grid cells along a mesh's largest extent, halved until it fits


# ---------------------------------------------------------------- geometry


def visual_model(robot) -> pin.GeometryModel:
    """The URDF's ``<visual>`` geometry as a Pinocchio geometry model.

    Parameters
    ----------
    robot : planner.model.robot.Robot

    Returns
    -------
    pinocchio.GeometryModel

    Raises
    ------
    PlannerError
        When Pinocchio cannot read the visual geometry.
    """
    try:
        return pin.buildGeomFromUrdf(
            robot.model, str(robot.urdf), pin.GeometryType.VISUAL, package_dirs=[str(robot.urdf.parent)]
        )
    except (RuntimeError, ValueError) as exc:
        raise PlannerError(f"{robot.urdf}: cannot read visual geometry: {str(exc).strip()[:200]}") from None


def shape_of(geometry) -> dict | None:
    """The page's description of one coal primitive (sizes in m), or None for other geometry.

    Parameters
    ----------
    geometry : coal.CollisionGeometry
        ``GeometryObject.geometry``; boxes, cylinders, spheres, capsules (along their
        local z axis, as in URDF) and meshes are drawn.

    Returns
    -------
    dict or None
        ``{"type": "box", "size": [x, y, z]}``, ``{"type": "cylinder" | "capsule",
        "radius": r, "length": l}``, ``{"type": "sphere", "radius": r}``, ``{"type":
        "mesh", "positions": ..., "indices": ..., "radius": r}`` (see :func:`_mesh`);
        None for any other kind.
    """
    kind = type(geometry).__name__
    if kind == "Box":
        return {"type": "box", "size": [round(2.0 * float(h), 6) for h in geometry.halfSide]}
    if kind in ("Cylinder", "Capsule"):
        return {
            "type": kind.lower(),
            "radius": round(float(geometry.radius), 6),
            "length": round(2.0 * float(geometry.halfLength), 6),
        }
    if kind == "Sphere":
        return {"type": "sphere", "radius": round(float(geometry.radius), 6)}
    if kind.startswith("BVHModel") and geometry.num_tris > 0:
        return _mesh(geometry)
    return None


def _mesh(geometry) -> dict:
    """A coal mesh as the page draws it: float32 vertices and uint32 triangles (base64),
    and the radius of its bounding sphere about the link frame."""
    vertices = np.array(geometry.vertices(), dtype=float).reshape(-1, 3)
    triangles = np.array(
        [[geometry.tri_indices(k)[i] for i in range(3)] for k in range(geometry.num_tris)], dtype=np.int64
    )
    vertices, triangles = decimated(vertices, triangles, MAX_MESH_TRIANGLES)
    return {
        "type": "mesh",
        "positions": base64.b64encode(vertices.astype("<f4").tobytes()).decode(),
        "indices": base64.b64encode(triangles.astype("<u4").tobytes()).decode(),
        "radius": round(float(np.linalg.norm(vertices, axis=1).max()), 6),
    }


def decimated(vertices: np.ndarray, triangles: np.ndarray, most: int) -> tuple[np.ndarray, np.ndarray]:
    """At most ``most`` triangles: vertices merged on a grid (their cell's mean), the grid
    coarsened until the triangles that do not collapse are few enough; unchanged if they are.

    Parameters
    ----------
    vertices : (V, 3) [m]
    triangles : (T, 3) vertex indices
    """
    if len(triangles) <= most:
        return vertices, triangles
    lo, extent = vertices.min(axis=0), float(np.ptp(vertices, axis=0).max()) or 1.0
    cells = _CLUSTER_START
    while True:
        keys = np.floor((vertices - lo) / (extent / cells)).astype(np.int64)
        _, cluster, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
        cluster = cluster.ravel()
        tris = cluster[triangles]
        tris = tris[(tris[:, 0] != tris[:, 1]) & (tris[:, 1] != tris[:, 2]) & (tris[:, 0] != tris[:, 2])]
        if len(tris) <= most or cells <= 2:
            merged = np.zeros((len(counts), 3))
            np.add.at(merged, cluster, vertices)
            return merged / counts[:, None], np.unique(np.sort(tris, axis=1), axis=0)
        cells //= 2


def scene_shapes(robot, geom: pin.GeometryModel) -> tuple[list[dict], list[int], list[str]]:
    """Shapes the page draws: the visual primitives, then one marker per wheel.

    Parameters
    ----------
    robot : planner.model.robot.Robot
    geom : pinocchio.GeometryModel
        From :func:`visual_model`.

    Returns
    -------
    shapes : list of dict
        :func:`shape_of` plus ``link`` (the URDF link), ``body`` (Pinocchio joint id of
        the body: 1 is the base) and ``color`` (RGBA, or None: the page picks one per body).
        Wheel markers are ``{"type": "wheel", "axis": [x, y, z], ...}`` in the wheel
        joint's frame.
    drawn : list of int
        Geometry-object index of each drawn primitive (same order as the first shapes).
    skipped : list of str
        Geometry objects with nothing to draw (an empty mesh): named on the page.
    """
    shapes, drawn, skipped = [], [], []
    for gi, go in enumerate(geom.geometryObjects):
        shape = shape_of(go.geometry)
        if shape is None:
            skipped.append(go.name)
            continue
        color = [round(float(c), 3) for c in go.meshColor]
        link = robot.model.frames[go.parentFrame].name
        shapes.append(shape | {"link": link, "body": int(go.parentJoint), "color": _custom(color)})
        drawn.append(gi)
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, pin.neutral(robot.model))
    for name, jid in zip(robot.wheel_joints, robot.wheel_ids):
        axis = np.asarray(data.joints[jid].S).reshape(6, -1)[3:6, 0]  # angular part of the motion subspace, joint frame
        shapes.append(
            {"type": "wheel", "axis": [round(float(a), 6) for a in axis], "link": name, "body": int(jid), "color": None}
            | _WHEEL_MARKER
        )
    return shapes, drawn, skipped


def _custom(color: list[float]) -> list[float] | None:
    return None if np.allclose(color, _DEFAULT_COLOR) else color


# ---------------------------------------------------------------- poses


def frame_indices(t: np.ndarray, dt: float = FRAME_DT) -> np.ndarray:
    """Indices of the samples nearest to 0, dt, 2 dt, ... and of the last sample.

    Parameters
    ----------
    t : (N,) sample times [s], increasing
    dt : frame spacing [s]

    Returns
    -------
    (F,) int array, increasing, first 0, last N - 1
    """
    if dt <= 0:
        raise PlannerError(f"frame spacing must be positive, got {dt:g} s")
    frames = (t[-1] - t[0]) / dt
    if not frames <= MAX_FRAMES:
        raise PlannerError(
            f"{t[-1] - t[0]:.4g} s of samples at {dt:g} s a frame is {frames:.3g} frames; the view shows at most "
            f"{MAX_FRAMES} (a plan of up to {MAX_FRAMES * dt:g} s)"
        )
    targets = np.arange(t[0], t[-1], dt)
    idx = np.clip(np.searchsorted(t, targets), 0, len(t) - 1)
    left = np.clip(idx - 1, 0, len(t) - 1)
    idx = np.where(np.abs(t[left] - targets) <= np.abs(t[idx] - targets), left, idx)
    return np.unique(np.r_[0, idx, len(t) - 1])


def wheel_angles(record: dict, nr: int) -> np.ndarray:
    """Wheel angles (N, nr) [rad]: the recorded wheel rates integrated (trapezoid) in RW mode, else zero."""
    t = np.asarray(record["t"], dtype=float)
    rates = np.asarray(record.get("wheel_rate") or np.zeros((len(t), nr)), dtype=float).reshape(len(t), -1)
    if record.get("mode") != "rw" or rates.shape[1] != nr:
        return np.zeros((len(t), nr))
    steps = 0.5 * (rates[1:] + rates[:-1]) * np.diff(t)[:, None]
    return np.vstack([np.zeros((1, nr)), np.cumsum(steps, axis=0)])


def base_positions(robot, Q: np.ndarray, quats: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """Base positions (F, 3) [m] that keep the system's centre of mass at the origin.

    Parameters
    ----------
    robot : planner.model.robot.Robot
    Q : (F, n) arm angles [rad]
    quats : (F, 4) base attitude [x, y, z, w]
    phi : (F, nr) wheel angles [rad]

    Returns
    -------
    (F, 3): minus the centre of mass (Pinocchio ``centerOfMass``) of the robot posed with
    the base at the origin; translating the base translates every body alike.
    """
    data = robot.model.createData()
    out = np.empty((len(Q), 3))
    for k in range(len(Q)):
        qp = robot.pin_configuration(Q[k], quats[k], np.zeros(3), phi[k])
        out[k] = -np.asarray(pin.centerOfMass(robot.model, data, qp))
    return out


def placements(robot, geom: pin.GeometryModel, drawn, Q, quats, positions, phi) -> np.ndarray:
    """World placements (F, M, 7) of every drawn shape: position [m] and quaternion [x, y, z, w].

    Parameters
    ----------
    robot : planner.model.robot.Robot
    geom : pinocchio.GeometryModel
    drawn : list of int
        Geometry-object indices (the first shapes of :func:`scene_shapes`); the wheel
        markers follow, posed by their joints' placements.
    Q, quats, positions, phi : (F, n), (F, 4), (F, 3), (F, nr)
        Arm angles, base attitude and position, wheel angles per frame.

    Returns
    -------
    (F, len(drawn) + nr, 7) array; each object's quaternion keeps one hemisphere from
    frame to frame, so that the page may interpolate component-wise.
    """
    data, gdata = robot.model.createData(), pin.GeometryData(geom)
    out = np.empty((len(Q), len(drawn) + robot.nr, 7))
    for k in range(len(Q)):
        qp = robot.pin_configuration(Q[k], quats[k], positions[k], phi[k])
        pin.forwardKinematics(robot.model, data, qp)
        pin.updateGeometryPlacements(robot.model, data, geom, gdata)
        poses = [gdata.oMg[gi] for gi in drawn] + [data.oMi[jid] for jid in robot.wheel_ids]
        for m, M in enumerate(poses):
            out[k, m, :3] = M.translation
            out[k, m, 3:] = pin.Quaternion(M.rotation).coeffs()
    for k in range(1, len(out)):  # q and -q are one rotation: keep neighbours on one side
        flip = np.einsum("mi,mi->m", out[k, :, 3:], out[k - 1, :, 3:]) < 0
        out[k, flip, 3:] *= -1.0
    return out


def encode_int16(ints: np.ndarray) -> str:
    """Base64 of integer values as little-endian int16 (the page decodes it into an Int16Array)."""
    ints = np.asarray(ints)
    if np.abs(ints).max(initial=0) > _INT16:
        raise PlannerError(f"value {np.abs(ints).max():g} does not fit int16")
    return base64.b64encode(ints.astype("<i2").tobytes()).decode("ascii")


def quantise_poses(poses: np.ndarray) -> dict:
    """Poses (F, M, 7) as int16: positions in units of ``pos_unit`` [m], quaternions in 1/32767.

    ``pos_unit`` is 0.1 mm, or coarser when the robot reaches beyond 3.2 m from the origin.
    """
    reach = float(np.abs(poses[..., :3]).max(initial=0.0))
    unit = max(_MIN_POS_UNIT, reach / (_INT16 - 1))
    ints = np.concatenate([np.round(poses[..., :3] / unit), np.round(poses[..., 3:] * _INT16)], axis=-1)
    return {"pos_unit": unit, "quat_unit": 1.0 / _INT16, "objects": int(poses.shape[1]), "pose": encode_int16(ints)}
