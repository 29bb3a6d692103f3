"""What every body-shape model shares: the :class:`Part` and :class:`BuiltBody` records, the
:class:`ShapeModel` protocol that the capsule model (:mod:`.body`) and the mesh-link model
(:mod:`.links`) implement, and the floor clearance that both keep after an edit.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import mujoco
import numpy as np

from torchrl_abs.mjcf import drop_render_assets
from torchrl_abs.morphology.geometry import lowest_point
from torchrl_abs.robots import Robot

__all__ = ["BuiltBody", "Part", "ShapeModel", "clearance", "keep_clearance_of", "load_model_spec"]


@dataclass(frozen=True)
class Part:
    """One body part: a geom of the robot.

    Attributes:
        name: display name (``"right thigh"``).
        geom: MJCF geom name.
        geom_id: geom index in the compiled model.
        body: MJCF name of the body holding the geom (``""`` if unnamed).
        body_id: body index in the compiled model.
        geom_type: ``"capsule"``, ``"cylinder"`` or ``"sphere"``.
        length: nominal segment length in m (capsules and cylinders, caps excluded), else None.
        thickness: nominal radius in m.
        geom_ids: every geom of the part when it has several (a mesh link's visual and collision
            meshes, :mod:`~torchrl_abs.morphology.links`); empty: just ``geom_id``.
    """

    name: str
    geom: str
    geom_id: int
    body: str
    body_id: int
    geom_type: str
    length: float | None
    thickness: float
    geom_ids: tuple[int, ...] = ()

    @property
    def has_length(self) -> bool:
        return self.length is not None

    @property
    def all_geoms(self) -> tuple[int, ...]:
        """The geom ids that make up the part (what a picture colours)."""
        return self.geom_ids or (self.geom_id,)


@dataclass(frozen=True)
class BuiltBody:
    """The result of :meth:`BodyModel.build`.

    Attributes:
        spec: the edited spec (already compiled into ``model``).
        model: the compiled model.
        root_shift: vertical shift (m) applied to the root to keep the nominal clearance.
    """

    spec: mujoco.MjSpec
    model: mujoco.MjModel
    root_shift: float

    def healthy_z_range(self, nominal: tuple[float, float], *, follow_body: bool = False) -> tuple[float, float]:
        """The healthy-height window of a task for this body.

        Gymnasium's tasks end an episode when the root height leaves a fixed window
        (Walker2d (0.8, 2.0), Humanoid (1.0, 2.0), Ant (0.2, 1.0)). With ``follow_body=False``
        (the default, as in Gymnasium and the paper) the window stays fixed: at eps <= 0.1
        the root moves by at most a few centimetres. With ``follow_body=True`` the window
        moves with the root shift, so a much longer or shorter body is judged by its own
        standing height.
        """
        lo, hi = nominal
        if follow_body:
            return (lo + self.root_shift, hi + self.root_shift)
        return (lo, hi)


@runtime_checkable
class ShapeModel(Protocol):
    """A robot's body-shape model: its parts and the edit that rescales them (attack- and eps-agnostic).

    Attributes:
        robot: the registered robot.
        xml_path: its MJCF file.
        model: the nominal compiled model.
        parts: every part, in the MJCF's order; ``length_parts`` those with a length,
            ``thickness_parts`` those with a thickness (all of them).
        nominal_clearance: height (m) of the lowest collidable point of the nominal body.
    """

    robot: Robot
    xml_path: str
    model: mujoco.MjModel
    parts: list[Part]
    length_parts: list[Part]
    thickness_parts: list[Part]
    nominal_clearance: float

    def nominal_spec(self) -> mujoco.MjSpec:
        """A fresh copy of the unmodified spec."""
        ...

    def build(
        self,
        length_delta: np.ndarray | None = None,
        thickness_delta: np.ndarray | None = None,
        *,
        keep_clearance: bool = True,
    ) -> BuiltBody:
        """The body with lengths ``(1 + length_delta) * length`` and thicknesses likewise, compiled."""
        ...

    def measure(self, model: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray]:
        """Lengths and thicknesses (m) of the parts in a compiled model of this robot."""
        ...


def load_model_spec(robot: Robot, *, render_assets: bool = True) -> tuple[str, mujoco.MjSpec]:
    """The robot's MJCF path and a fresh spec of it, with its world arena (``Robot.arena_bytes``);
    without ``render_assets``, its textures removed (:func:`torchrl_abs.mjcf.drop_render_assets`:
    the bodies that worlds simulate and nobody draws)."""
    path = robot.resolve_xml_path()
    spec = robot.load_spec()
    if not render_assets:
        drop_render_assets(spec)
    if robot.arena_bytes is not None:  # every world's MjData arena (see Robot.arena_bytes)
        spec.memory = int(robot.arena_bytes)
        spec.nstack = -1  # the older way to size it (HalfCheetah's MJCF): one of the two
    return path, spec


def clearance(model: mujoco.MjModel) -> float:
    """Height (m) of the lowest collidable point of ``model`` at ``qpos0``."""
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    return lowest_point(model, data)


def _shift_keyframes(spec, model, roots, shift: float) -> None:
    """The keyframes follow the shifted roots: the height of each root's free joint in every keyframe
    that sets qpos moves by ``shift`` (a deploy that resets to a keyframe starts the body on the floor
    as the nominal one, in this package's env and in an exported MJCF alike)."""
    adrs = [
        int(model.jnt_qposadr[j])
        for j in range(model.njnt)
        if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE and int(model.jnt_bodyid[j]) in set(roots)
    ]
    for key in spec.keys:
        qpos = np.array(key.qpos)
        if not adrs or len(qpos) != model.nq:
            continue
        for adr in adrs:
            qpos[adr + 2] += shift
        key.qpos = qpos


def keep_clearance_of(spec, model, roots, nominal: float, fix=None) -> tuple[mujoco.MjModel, float]:
    """Raise or lower the root bodies ``roots`` of an edited ``spec`` (compiled into ``model``) so that
    its lowest point keeps the ``nominal`` clearance; ``fix(spec)`` runs after the shift, before the
    spec is compiled again. Returns the model and the shift (m)."""
    shift = nominal - clearance(model)
    if shift == 0.0:
        return model, 0.0
    for b in roots:
        pos = np.array(spec.bodies[b].pos)
        pos[2] += shift
        spec.bodies[b].pos = pos
    _shift_keyframes(spec, model, roots, shift)
    if fix is not None:
        fix(spec)
    return spec.compile(), float(shift)
