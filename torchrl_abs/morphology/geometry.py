"""Geometry helpers on compiled MuJoCo models: segments, anchors, lowest points.

All positions are in metres. Functions take a compiled ``mujoco.MjModel`` (and, where a
pose is needed, an ``MjData`` on which ``mj_kinematics`` has run).
"""

from __future__ import annotations

import mujoco
import numpy as np

__all__ = [
    "LENGTH_GEOM_TYPES",
    "THICKNESS_GEOM_TYPES",
    "body_reference_point",
    "closest_point_on_segment",
    "geom_segment",
    "lowest_point",
    "rotate",
]

#: geom types that have a segment length (``size[1]`` is the half-length) and a radius.
LENGTH_GEOM_TYPES = frozenset({int(mujoco.mjtGeom.mjGEOM_CAPSULE), int(mujoco.mjtGeom.mjGEOM_CYLINDER)})
#: geom types that have a thickness (``size[0]`` is the radius).
THICKNESS_GEOM_TYPES = LENGTH_GEOM_TYPES | {int(mujoco.mjtGeom.mjGEOM_SPHERE)}

_ROTATIONAL_JOINTS = frozenset(
    int(t) for t in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_BALL, mujoco.mjtJoint.mjJNT_FREE)
)


def rotate(quat: np.ndarray, vec: np.ndarray) -> np.ndarray:
    """Rotate ``vec`` (3,) by the unit quaternion ``quat`` (4,) (w, x, y, z)."""
    out = np.zeros(3)
    mujoco.mju_rotVecQuat(out, np.asarray(vec, dtype=np.float64), np.asarray(quat, dtype=np.float64))
    return out


def geom_segment(model: mujoco.MjModel, geom_id: int) -> tuple[np.ndarray, np.ndarray, float]:
    """Segment of a capsule or cylinder in its body's frame.

    Returns:
        ``(center (3,), unit axis (3,), half_length)``.
    """
    center = model.geom_pos[geom_id].copy()
    axis = rotate(model.geom_quat[geom_id], np.array([0.0, 0.0, 1.0]))
    return center, axis, float(model.geom_size[geom_id, 1])


def body_reference_point(model: mujoco.MjModel, body_id: int) -> np.ndarray:
    """Where a body attaches to its parent, in the body's own frame.

    The position of its first rotational (hinge, ball or free) joint; a body without one
    (welded, or only sliding) attaches at its origin.
    """
    start = model.body_jntadr[body_id]
    for j in range(start, start + model.body_jntnum[body_id]):
        if int(model.jnt_type[j]) in _ROTATIONAL_JOINTS:
            return model.jnt_pos[j].copy()
    return np.zeros(3)


def closest_point_on_segment(point: np.ndarray, p0: np.ndarray, p1: np.ndarray) -> np.ndarray:
    """The point of the segment ``[p0, p1]`` nearest to ``point`` (all (3,))."""
    d = p1 - p0
    denom = float(d @ d)
    t = 0.0 if denom == 0.0 else float(np.clip((point - p0) @ d / denom, 0.0, 1.0))
    return p0 + t * d


def lowest_point(model: mujoco.MjModel, data: mujoco.MjData) -> float:
    """Height (m) of the lowest point of every collidable geom that is not on the world body.

    A geom collides by its ``contype``/``conaffinity`` or by an explicit contact ``<pair>`` (MuJoCo
    Playground's feet-only scenes: every geom has ``contype="0"``, the feet touch the floor by pairs).
    ``data`` must hold a pose on which ``mj_kinematics`` has run.
    """
    low = np.inf
    paired = set(model.pair_geom1.tolist()) | set(model.pair_geom2.tolist()) if model.npair else set()
    for g in range(model.ngeom):
        if model.geom_bodyid[g] == 0 or (
            model.geom_contype[g] == 0 and model.geom_conaffinity[g] == 0 and g not in paired
        ):
            continue
        z = data.geom_xpos[g, 2]
        zrow = data.geom_xmat[g].reshape(3, 3)[2]  # z components of the geom's local axes
        size = model.geom_size[g]
        gtype = model.geom_type[g]
        if gtype == mujoco.mjtGeom.mjGEOM_SPHERE:
            bottom = z - size[0]
        elif gtype == mujoco.mjtGeom.mjGEOM_CAPSULE:
            bottom = z - abs(zrow[2]) * size[1] - size[0]
        elif gtype == mujoco.mjtGeom.mjGEOM_CYLINDER:
            bottom = z - abs(zrow[2]) * size[1] - size[0] * np.sqrt(max(0.0, 1.0 - zrow[2] ** 2))
        elif gtype == mujoco.mjtGeom.mjGEOM_BOX:
            bottom = z - float(np.abs(zrow) @ size)
        elif gtype == mujoco.mjtGeom.mjGEOM_ELLIPSOID:
            bottom = z - float(np.sqrt(np.sum((zrow * size) ** 2)))
        elif gtype == mujoco.mjtGeom.mjGEOM_MESH and model.geom_dataid[g] >= 0:  # its lowest vertex
            mesh = model.geom_dataid[g]
            adr, num = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
            bottom = z + float(np.min(model.mesh_vert[adr : adr + num].astype(np.float64) @ zrow))
        else:  # height fields and the rest: bounding sphere, a conservative bound
            bottom = z - model.geom_rbound[g]
        low = min(low, float(bottom))
    if not np.isfinite(low):
        raise ValueError("the model has no collidable geom outside the world body")
    return low
