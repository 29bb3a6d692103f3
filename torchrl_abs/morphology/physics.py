"""Physical mismatches beyond shape: a box of relative changes of masses, friction, joints and
actuators, with the interface of :class:`~torchrl_abs.morphology.BodyShapeSpace` (issue #34, in
progress on this branch: the model edits and their checks against MuJoCo's compiler; the attack,
composition of families, latency and the report come next).

    >>> from torchrl_abs.morphology.physics import PhysicsSpace
    >>> space = PhysicsSpace("walker2d", "mass", eps=0.1)
    >>> space.names[:2], space.dim
    (['torso mass', 'right thigh mass'], 7)
    >>> model = space.apply([0.1] + [0.0] * 6)      # the torso 10% heavier, the rest nominal

Each family, for the value ``v`` of a parameter and ``delta`` in ``[-eps, eps]``:

================  ===================================================================  =====================
family            what changes                                                         compiled field
================  ===================================================================  =====================
``mass``          each body's mass x (1 + delta), its inertia with it (same shape)     ``body_mass``, ``body_inertia``
``com``           each part's centre of mass moved along its long axis by              ``body_ipos``
                  delta x its length (towards the part's far end from its joint)
``friction``      sliding friction of the floor and of each foot x (1 + delta)         ``geom_friction[:, 0]``
``damping``       each joint's damping x (1 + delta)                                   ``dof_damping``
``armature``      each joint's armature x (1 + delta)                                  ``dof_armature``
``frictionloss``  each joint's dry friction x (1 + delta)                              ``dof_frictionloss``
``actuator``      each actuator's strength x (1 + delta): gear (motors), kp and kd      ``actuator_gear``, ``gainprm``,
                  (position servos); a task's software PD (the Unitree humanoids):      ``biasprm``, ``ctrlrange``,
                  its kp and kd, as gear x (1 + delta) within the nominal torque limits ``forcerange``
================  ===================================================================  =====================

A joint parameter whose nominal value is zero (MuJoCo's default) has no scale to change: there it
is ``reference x |delta|`` (:data:`ZERO_NOMINAL_REFERENCE`: at eps = 0.1 up to 1 N m s/rad of damping,
0.1 kg m^2 of armature, 1 N m of dry friction). "Feet" are the collidable geoms of the bodies that
have no child body (MuJoCo combines two geoms' friction by their maximum, so a foot changes its
contacts only above the floor's value, and the floor changes all of them). ``delta = 0`` is the
nominal model bit for bit.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from torchrl_abs.choices import LATENCY, PHYSICS_FAMILIES
from torchrl_abs.morphology.base import BuiltBody, ShapeModel
from torchrl_abs.morphology.models import body_model
from torchrl_abs.morphology.space import BodyShapeSpace, ModelSpace, check_delta
from torchrl_abs.robots import Robot
from torchrl_abs.robots.tasks import PDTask

__all__ = [
    "LATENCY",
    "MAX_LATENCY",
    "PHYSICS_FAMILIES",
    "SHAPE_KINDS",
    "ZERO_NOMINAL_REFERENCE",
    "LatencySpace",
    "PerturbationSpace",
    "PhysicsParameter",
    "PhysicsSpace",
    "attack_families",
    "parse_attack",
    "perturbation_space",
    "software_pd",
]

#: a joint parameter whose nominal is zero becomes ``reference x |delta|`` (SI units)
ZERO_NOMINAL_REFERENCE = {"damping": 10.0, "armature": 1.0, "frictionloss": 10.0}


@dataclass(frozen=True)
class PhysicsParameter:
    """One perturbed parameter: ``family``, display ``name``, the element it belongs to (``kind``:
    body, geom, joint or actuator, and its ``index`` in the compiled model) and its ``nominal`` value
    (``com``: the part's length, and ``axis`` the unit direction the centre moves along, body frame)."""

    family: str
    name: str
    kind: str
    index: int
    nominal: float
    axis: tuple[float, float, float] | None = None

    def value(self, delta: float) -> float:
        """The parameter's value at ``delta`` (``com``: the shift along the axis, m)."""
        if self.family == "com":
            return self.nominal * delta
        if self.nominal == 0.0 and self.family in ZERO_NOMINAL_REFERENCE:
            return ZERO_NOMINAL_REFERENCE[self.family] * abs(delta)
        return self.nominal * (1.0 + delta)


class PhysicsSpace(ModelSpace):
    """The box ``||delta||_inf <= eps`` of one family of physical parameters of a robot.

    Same interface as :class:`~torchrl_abs.morphology.BodyShapeSpace`: ``dim``, ``names``,
    ``nominal``, :meth:`validate`, :meth:`sample`, :meth:`build`, :meth:`apply`, :meth:`to_xml`,
    :meth:`measure`, :meth:`table`.
    """

    def __init__(self, robot: str | Robot, family: str = "mass", eps: float = 0.1, *, render_assets: bool = True):
        if family not in PHYSICS_FAMILIES:
            raise ValueError(f"family must be one of {list(PHYSICS_FAMILIES)}, got {family!r}")
        if isinstance(eps, bool) or not isinstance(eps, int | float | np.floating) or not 0.0 < float(eps) < 1.0:
            raise ValueError(f"eps must be a number in (0, 1), got {eps!r}")
        self.body: ShapeModel = body_model(robot, render_assets=render_assets)
        self.robot = self.body.robot
        self.attack = self.family = family
        self.eps = float(eps)
        self.parameters: list[PhysicsParameter] = _FIND[family](self.body)
        if not self.parameters:
            raise ValueError(f"robot {self.robot.name!r} has no {family} parameter to perturb")
        self.names = [p.name for p in self.parameters]
        self.nominal = np.array([p.nominal for p in self.parameters])

    def __repr__(self) -> str:
        return f"PhysicsSpace(robot={self.robot.name!r}, family={self.family!r}, eps={self.eps}, dim={self.dim})"

    @property
    def dim(self) -> int:
        return len(self.parameters)

    def validate(self, delta, *, batch: bool = False) -> np.ndarray:
        """``delta`` as float64, ``(dim,)`` (``(N, dim)`` with ``batch``), in the box; ValueError naming it."""
        return check_delta(
            delta, self.dim, self.eps, batch=batch, what=f"{self.family} on {self.robot.name}", names=self.names
        )

    def sample(self, n: int, rng: np.random.Generator | int | None = None) -> np.ndarray:
        """``n`` deltas uniform in the box, ``(n, dim)``."""
        rng = np.random.default_rng(rng)
        return rng.uniform(-self.eps, self.eps, size=(int(n), self.dim))

    def build(self, delta) -> BuiltBody:
        """Edit a fresh copy of the robot's spec and compile it (no root shift: the shape is the same)."""
        d = self.validate(delta)
        spec = self.body.nominal_spec()
        if not np.any(d):
            return BuiltBody(spec=spec, model=spec.compile(), root_shift=0.0)
        self.edit(spec, self.body.model, d)
        return BuiltBody(spec=spec, model=spec.compile(), root_shift=0.0)

    def edit(self, spec: mujoco.MjSpec, model: mujoco.MjModel, delta: np.ndarray) -> None:
        """Apply ``delta`` to ``spec`` in place; ``model``: ``spec`` compiled as it is now (the values
        the relative changes start from, e.g. after a shape edit of a composite space)."""
        _EDIT[self.family](spec, model, self.parameters, np.asarray(delta, dtype=np.float64))

    def measure(self, model: mujoco.MjModel) -> np.ndarray:
        """The ``(dim,)`` values of this space's parameters in a compiled model (``com``: each centre's
        shift along its axis from the nominal one, m)."""
        values = np.array([_MEASURE[self.family](model, p) for p in self.parameters])
        if self.family == "com":
            values -= np.array([_MEASURE["com"](self.body.model, p) for p in self.parameters])
        return values

    def table(self, delta: Sequence[float]) -> list[dict]:
        """Per-parameter rows: name, family, nominal, perturbed value, delta in percent."""
        d = self.validate(delta)
        return [
            {
                "part": p.name,
                "family": p.family,
                "nominal": 0.0 if p.family == "com" else p.nominal,
                "perturbed": p.value(float(x)),
                "delta_percent": float(100 * x),
            }
            for p, x in zip(self.parameters, d, strict=True)
        ]


# ---------------------------------------------------------------------------- finding the parameters
def _body_label(body: ShapeModel, b: int) -> str:
    """A body's display name: its part's (the first part on it), else its MJCF name."""
    for part in body.parts:
        if part.body_id == b:
            return part.name
    return mujoco.mj_id2name(body.model, mujoco.mjtObj.mjOBJ_BODY, b) or f"body {b}"


def _masses(body: ShapeModel) -> list[PhysicsParameter]:
    m = body.model
    return [
        PhysicsParameter("mass", f"{_body_label(body, b)} mass", "body", b, float(m.body_mass[b]))
        for b in range(1, m.nbody)
        if m.body_mass[b] > 0
    ]


def _centres(body: ShapeModel) -> list[PhysicsParameter]:
    """One parameter per part with a length: its body's centre of mass moves along the part's axis."""
    m = body.model
    out, seen = [], set()
    for part in body.length_parts:
        b = part.body_id
        if b in seen or m.body_mass[b] <= 0:
            continue
        seen.add(b)
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, m.geom_quat[part.geom_id])
        axis = rot.reshape(3, 3)[:, 2].copy()  # a capsule's or cylinder's axis, in the body frame
        if body.robot.links:  # a mesh link (its geoms are meshes and housings): towards its child joint
            children = np.nonzero(m.body_parentid == b)[0]
            if len(children):
                axis = m.body_pos[children[0]] / max(np.linalg.norm(m.body_pos[children[0]]), 1e-12)
        joint = m.jnt_pos[m.body_jntadr[b]] if m.body_jntnum[b] > 0 else np.zeros(3)
        if np.dot(axis, m.geom_pos[part.geom_id] - joint) < 0:  # towards the far end from the joint
            axis = -axis
        unit = tuple(float(a) for a in axis)
        out.append(PhysicsParameter("com", f"{part.name} centre of mass", "body", b, float(part.length), unit))
    return out


def _feet_and_floor(body: ShapeModel) -> list[PhysicsParameter]:
    m = body.model
    parents = set(int(p) for p in m.body_parentid[1:])
    out = []
    for g in range(m.ngeom):
        collides = m.geom_contype[g] != 0 or m.geom_conaffinity[g] != 0
        b = int(m.geom_bodyid[g])
        if not collides or m.geom_friction[g, 0] <= 0:
            continue
        if b == 0:
            name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or "floor"
            out.append(PhysicsParameter("friction", f"{name} friction", "geom", g, float(m.geom_friction[g, 0])))
        elif b not in parents:  # a leaf body: a foot (or a hand)
            label = body.robot.display_name(mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or f"geom {g}")
            out.append(PhysicsParameter("friction", f"{label} friction", "geom", g, float(m.geom_friction[g, 0])))
    return out


def _joints(family: str) -> Callable[[ShapeModel], list[PhysicsParameter]]:
    field = {"damping": "dof_damping", "armature": "dof_armature", "frictionloss": "dof_frictionloss"}[family]

    def find(body: ShapeModel) -> list[PhysicsParameter]:
        m = body.model
        out = []
        for j in range(m.njnt):
            if m.body_parentid[m.jnt_bodyid[j]] == 0:
                continue  # a root joint (free, or Walker2d's rootx / rootz / rooty): the body's own motion
            name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) or f"joint {j}"
            dof = int(m.jnt_dofadr[j])
            label = f"{name.replace('_', ' ')} {family}"
            out.append(PhysicsParameter(family, label, "joint", j, float(getattr(m, field)[dof])))
        return out

    return find


def software_pd(robot: Robot) -> bool:
    """Whether the robot's task computes PD torques itself (:class:`~torchrl_abs.robots.tasks.PDTask`,
    the Unitree humanoids): its motors' ``gear`` times the task's kp and kd are its gains."""
    return robot.task is not None and isinstance(robot.make_task(), PDTask)


def _actuators(body: ShapeModel) -> list[PhysicsParameter]:
    m = body.model
    pd = software_pd(body.robot)
    out = []
    for a in range(m.nu):
        name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, a)
        if not name and m.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT:  # unnamed: by its joint
            name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, int(m.actuator_trnid[a, 0]))
        name = (name or f"actuator {a}").replace("_", " ")
        servo = m.actuator_biastype[a] == mujoco.mjtBias.mjBIAS_AFFINE
        nominal = float(m.actuator_gainprm[a, 0]) if servo else float(m.actuator_gear[a, 0])
        label = f"{name} PD gains" if pd or servo else f"{name} strength"
        out.append(PhysicsParameter("actuator", label, "actuator", a, nominal))
    return out


_FIND: dict[str, Callable[[ShapeModel], list[PhysicsParameter]]] = {
    "mass": _masses,
    "com": _centres,
    "friction": _feet_and_floor,
    "damping": _joints("damping"),
    "armature": _joints("armature"),
    "frictionloss": _joints("frictionloss"),
    "actuator": _actuators,
}


# ---------------------------------------------------------------------------- the edits
def _edit_masses(spec: mujoco.MjSpec, m: mujoco.MjModel, params, d) -> None:
    scale = {p.index: 1.0 + float(x) for p, x in zip(params, d, strict=True)}
    total_before = float(m.body_mass.sum())
    for b, s in scale.items():
        if s == 1.0:
            continue
        sb = spec.bodies[b]
        if sb.explicitinertial:
            sb.mass = sb.mass * s
            sb.inertia = np.asarray(sb.inertia) * s
            full = np.asarray(sb.fullinertia)
            if np.all(np.isfinite(full)):
                sb.fullinertia = full * s
            continue
        for g in np.nonzero(m.geom_bodyid == b)[0]:
            geom = spec.geoms[int(g)]
            if geom.mass is not None and math.isfinite(geom.mass):
                geom.mass = geom.mass * s
            else:
                geom.density = geom.density * s
    if spec.compiler.settotalmass > 0:  # the compiler rescales every mass to this total: the new one
        extra = sum((s - 1.0) * float(m.body_mass[b]) for b, s in scale.items())
        spec.compiler.settotalmass = total_before + extra


def _edit_centres(spec: mujoco.MjSpec, m: mujoco.MjModel, params, d) -> None:
    """Each moved centre needs an explicit inertial: the compiled nominal one, its position shifted
    (the mass and the inertia about the centre stay). A compiler that rescales every mass to a total
    (``settotalmass``) would rescale these too: there every body gets its compiled inertial."""
    moved = {p.index: (p, float(x)) for p, x in zip(params, d, strict=True) if x != 0.0}
    rescales = spec.compiler.settotalmass > 0
    if spec.compiler.inertiafromgeom == mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_TRUE:
        # Gymnasium's MJCFs compute every inertial from the geoms, explicit ones included: "auto"
        # computes those of the other bodies as before and takes the explicit ones as given
        spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_AUTO
    targets = range(1, m.nbody) if rescales else moved
    for b in targets:
        sb = spec.bodies[b]
        sb.explicitinertial = True
        sb.mass = float(m.body_mass[b])
        sb.inertia = np.array(m.body_inertia[b])
        sb.fullinertia = np.full(6, np.nan)
        sb.iquat = np.array(m.body_iquat[b])
        ipos = np.array(m.body_ipos[b])
        if b in moved:
            p, x = moved[b]
            ipos = ipos + p.value(x) * np.asarray(p.axis)
        sb.ipos = ipos
    if rescales:
        spec.compiler.settotalmass = -1


def _edit_friction(spec: mujoco.MjSpec, m: mujoco.MjModel, params, d) -> None:
    for p, x in zip(params, d, strict=True):
        f = np.array(spec.geoms[p.index].friction)
        f[0] = p.value(float(x))
        spec.geoms[p.index].friction = f


def _edit_joints(attr: str):
    def edit(spec: mujoco.MjSpec, m: mujoco.MjModel, params, d) -> None:
        for p, x in zip(params, d, strict=True):
            joint = spec.joints[p.index]
            value = p.value(float(x))
            if attr == "damping":
                v = np.array(joint.damping)
                v[0] = value
                joint.damping = v
            else:
                setattr(joint, attr, value)

    return edit


def _edit_actuators(spec: mujoco.MjSpec, m: mujoco.MjModel, params, d) -> None:
    """Motors: gear x s. Position servos: kp and kd x s. A software PD task's motors (the Unitree
    humanoids): gear x s with the control and force ranges / s, so that the joint torque is
    ``clip(s x (kp e - kd qd))`` within the nominal limits: the task's kp and kd x s, exactly (a
    joint's ``actuatorfrcrange``, the H1-2's and G1's torque limits, is in joint space: unchanged)."""
    for p, x in zip(params, d, strict=True):
        s = 1.0 + float(x)
        act = spec.actuators[p.index]
        if m.actuator_biastype[p.index] == mujoco.mjtBias.mjBIAS_AFFINE:  # kp and kd of a position servo
            gain, bias = np.array(act.gainprm), np.array(act.biasprm)
            gain[0] *= s
            bias[1] *= s
            bias[2] *= s
            act.gainprm, act.biasprm = gain, bias
            continue
        gear = np.array(act.gear)
        gear[0] *= s
        act.gear = gear
        if p.name.endswith(" PD gains") and s != 1.0:  # keep the torque limits of the nominal motor
            if m.actuator_ctrllimited[p.index]:
                act.ctrlrange = np.array(m.actuator_ctrlrange[p.index]) / s
            if m.actuator_forcelimited[p.index]:
                act.forcerange = np.array(m.actuator_forcerange[p.index]) / s


_EDIT = {
    "mass": _edit_masses,
    "com": _edit_centres,
    "friction": _edit_friction,
    "damping": _edit_joints("damping"),
    "armature": _edit_joints("armature"),
    "frictionloss": _edit_joints("frictionloss"),
    "actuator": _edit_actuators,
}


def _measure_actuator(model: mujoco.MjModel, p: PhysicsParameter) -> float:
    if model.actuator_biastype[p.index] == mujoco.mjtBias.mjBIAS_AFFINE:
        return float(model.actuator_gainprm[p.index, 0])
    return float(model.actuator_gear[p.index, 0])


_MEASURE: dict[str, Callable[[mujoco.MjModel, PhysicsParameter], float]] = {
    "mass": lambda m, p: float(m.body_mass[p.index]),
    "com": lambda m, p: float(np.dot(m.body_ipos[p.index], np.asarray(p.axis))),
    "friction": lambda m, p: float(m.geom_friction[p.index, 0]),
    "damping": lambda m, p: float(m.dof_damping[m.jnt_dofadr[p.index]]),
    "armature": lambda m, p: float(m.dof_armature[m.jnt_dofadr[p.index]]),
    "frictionloss": lambda m, p: float(m.dof_frictionloss[m.jnt_dofadr[p.index]]),
    "actuator": _measure_actuator,
}


# ---------------------------------------------------------------------------- several families at once
SHAPE_KINDS = ("length", "thickness", "both")


def parse_attack(attack: str) -> list[tuple[str, float | int | None]]:
    """The families of an attack name and each one's own bound, in the order named.

    ``"length"``, ``"mass"``, ``"length,mass,friction"`` (every family in the attack's eps box), or
    with bounds of their own: ``"length,mass=0.2,friction=0.5"`` (mass within +-20%, friction
    +-50%) and ``"latency=K"`` (each action applied k in ``0..K`` control steps late; latency
    always names its K). At most one shape kind, each family once; ValueError naming the allowed
    values otherwise. Returns ``[(family, bound or None), ...]``.
    """
    if not isinstance(attack, str) or not attack.strip():
        raise ValueError(f"attack must be a name or comma-separated names, got {attack!r}")
    allowed = [*SHAPE_KINDS, *PHYSICS_FAMILIES, LATENCY]
    out: list[tuple[str, float | int | None]] = []
    for item in attack.split(","):
        name, sep, bound = (x.strip() for x in item.partition("="))
        if name not in allowed:
            raise ValueError(
                f"attack must be names of {allowed}, comma-separated (optionally name=bound), got {name!r}"
            )
        value: float | int | None = None
        if name == LATENCY:
            if not sep or not bound.isdigit() or not 1 <= int(bound) <= MAX_LATENCY:
                raise ValueError(
                    f"attack: latency names its largest delay in control steps, latency=K with K an int in "
                    f"[1, {MAX_LATENCY}], got {item.strip()!r}"
                )
            value = int(bound)
        elif sep:
            try:
                value = float(bound)
            except ValueError:
                value = float("nan")
            if not 0.0 < value < 1.0:
                raise ValueError(f"attack: {name}'s own bound must be a number in (0, 1), got {item.strip()!r}")
        out.append((name, value))
    names = [n for n, _ in out]
    if len(set(names)) != len(names):
        raise ValueError(f"attack names each family once, got {attack!r}")
    if sum(n in SHAPE_KINDS for n in names) > 1:
        raise ValueError(f"attack takes one shape kind of {list(SHAPE_KINDS)} ('both' is length and thickness)")
    return out


def attack_families(attack: str) -> list[str]:
    """The family names of an attack name (:func:`parse_attack` without the bounds)."""
    return [name for name, _ in parse_attack(attack)]


#: the longest action delay an attack may search, in control steps
MAX_LATENCY = 100


class LatencySpace:
    """The one-parameter space of an action delay: a box coordinate ``u`` in ``[-eps, eps]`` is the
    delay ``k = min(floor(|u| / eps x (K + 1)), K)`` control steps: ``K + 1`` equal bins of ``|u|``,
    no delay at the nominal ``u = 0``, the longest at the box's faces. Nothing in the model changes."""

    attack = family = LATENCY

    def __init__(self, robot: str | Robot, max_latency: int, eps: float, *, render_assets: bool = True):
        self.body = body_model(robot, render_assets=render_assets)
        self.robot = self.body.robot
        self.max_latency, self.eps = int(max_latency), float(eps)
        self.names = ["action latency"]
        self.nominal = np.zeros(1)
        self.dim = 1

    def steps(self, u) -> int:
        """The delay, in control steps, of box coordinate ``u`` (a number or a 1-array)."""
        x = min(abs(float(np.asarray(u, dtype=np.float64).reshape(-1)[0])) / self.eps, 1.0)  # float32 slack
        return int(min(math.floor(x * (self.max_latency + 1)), self.max_latency))

    def table(self, delta) -> list[dict]:
        k = self.steps(delta)
        return [
            {"part": self.names[0], "family": LATENCY, "nominal": 0.0, "perturbed": float(k), "delta_percent": None}
        ]


class PerturbationSpace(ModelSpace):
    """Several families at once, one ``delta`` over all of their parameters (the shape kind's
    first, then each other family's, in the order named), searched in one box ``[-eps, eps]^D``.

    The shape edit comes first (:class:`~torchrl_abs.morphology.BodyShapeSpace`, with its floor
    clearance); each physics family then changes the values of the body so built (a longer
    thigh's mass is its own mass x (1 + delta)). Names carry their family (``"right thigh
    length"``, ``"torso mass"``).

    A family with its own bound (``"length,mass=0.2"``, :func:`parse_attack`) keeps box
    coordinates in ``[-eps, eps]``: its relative change is ``delta x bound / eps`` (:meth:`changes`,
    the ``delta_percent`` of :meth:`table`), so one search, one vertex set and one certificate
    cover the product of the families' boxes. ``latency=K`` adds one coordinate, the delay
    (:class:`LatencySpace`): a task-level change that :meth:`latency_steps` reads and the envs apply
    (``max_latency``), not a model field. Without own bounds and latency, ``delta`` is each
    parameter's relative change, as in the single-family spaces.
    """

    def __init__(self, robot: str | Robot, attack: str, eps: float = 0.05, *, render_assets: bool = True):
        if isinstance(eps, bool) or not isinstance(eps, int | float | np.floating) or not 0.0 < float(eps) < 1.0:
            raise ValueError(f"eps must be a number in (0, 1), got {eps!r}")
        parsed = parse_attack(attack)
        self.attack = ",".join(n if b is None else f"{n}={b:g}" for n, b in parsed)
        self.eps = float(eps)
        bounds = dict(parsed)
        shape = [n for n, _ in parsed if n in SHAPE_KINDS]
        r = {"render_assets": render_assets}
        self.shape = BodyShapeSpace(robot, shape[0], bounds[shape[0]] or eps, **r) if shape else None
        self.physics = [PhysicsSpace(robot, n, b or eps, **r) for n, b in parsed if n in PHYSICS_FAMILIES]
        self.latency = LatencySpace(robot, bounds[LATENCY], eps, **r) if LATENCY in bounds else None
        self.components = [
            *([self.shape] if self.shape else []),
            *self.physics,
            *([self.latency] if self.latency else []),
        ]
        first = self.components[0]
        self.body, self.robot = first.body, first.robot
        suffix = {"length": " length", "thickness": " thickness", "both": ""}
        shape_names = [n + suffix[self.shape.attack] for n in self.shape.names] if self.shape else []
        other = [n for c in self.components if c is not self.shape for n in c.names]
        self.names = shape_names + other
        self.families = [c.attack for c in self.components for _ in range(c.dim)]
        self.nominal = np.concatenate([c.nominal for c in self.components])
        self._bounds = np.cumsum([0] + [c.dim for c in self.components])
        #: per coordinate: the relative change of one unit of box coordinate (0 for latency)
        self.scale = np.concatenate(
            [np.full(c.dim, 0.0 if c is self.latency else c.eps / self.eps) for c in self.components]
        )

    def __repr__(self) -> str:
        return f"PerturbationSpace(robot={self.robot.name!r}, attack={self.attack!r}, eps={self.eps}, dim={self.dim})"

    @property
    def dim(self) -> int:
        return int(self._bounds[-1])

    @property
    def max_latency(self) -> int:
        """The longest delay the space holds (0: no latency family)."""
        return 0 if self.latency is None else self.latency.max_latency

    def latency_steps(self, delta) -> int:
        """The action delay of ``delta`` in control steps (0 without a latency family)."""
        return 0 if self.latency is None else self.latency.steps(self.split(delta)[-1])

    def split(self, delta) -> list[np.ndarray]:
        """``delta`` cut into each family's part (box coordinates)."""
        d = self.validate(delta)
        return [d[a:b] for a, b in itertools.pairwise(self._bounds)]

    def changes(self, delta) -> np.ndarray:
        """Each model parameter's relative change at box coordinates ``delta`` (latency: 0)."""
        return self.validate(delta) * self.scale

    def validate(self, delta, *, batch: bool = False) -> np.ndarray:
        return check_delta(
            delta, self.dim, self.eps, batch=batch, what=f"{self.attack} on {self.robot.name}", names=self.names
        )

    def sample(self, n: int, rng: np.random.Generator | int | None = None) -> np.ndarray:
        rng = np.random.default_rng(rng)
        return rng.uniform(-self.eps, self.eps, size=(int(n), self.dim))

    def _real(self, delta) -> list[np.ndarray]:
        """Each model family's part of ``delta`` as relative changes (latency left out)."""
        d = self.validate(delta) * self.scale
        parts = [d[a:b] for a, b in itertools.pairwise(self._bounds)]
        return parts[: len(parts) - (self.latency is not None)]

    def build(self, delta) -> BuiltBody:
        return self._build(delta)[0]

    def _build(self, delta) -> tuple[BuiltBody, list[tuple[np.ndarray, np.ndarray]]]:
        """The body, and each physics family's parameter values before and after its edit."""
        parts = self._real(delta)
        if self.shape is not None:
            built = self.shape.build(np.clip(parts.pop(0), -self.shape.eps, self.shape.eps))
            spec, model, shift = built.spec, built.model, built.root_shift
        else:
            spec, model, shift = self.body.nominal_spec(), self.body.model, 0.0
        values = []
        for space, d in zip(self.physics, parts, strict=True):
            before = space.measure(model)
            if np.any(d):
                space.edit(spec, model, d)
                model = spec.compile()
            values.append((before, space.measure(model)))
        return BuiltBody(spec=spec, model=model, root_shift=shift), values

    def table(self, delta: Sequence[float]) -> list[dict]:
        """Per-parameter rows, each with its ``family``: ``nominal`` and ``perturbed`` as compiled, a
        physics parameter's nominal being its value on the body the shape edit built (a longer
        thigh is heavier before its mass changes; ``com``: the shift in m); ``delta_percent`` the
        relative change; latency's ``perturbed`` the delay in control steps."""
        rows = []
        if self.shape is not None:
            rows += [{**r, "family": self.shape.attack} for r in self.shape.table(self._real(delta)[0])]
        _, values = self._build(delta)
        for space, (before, after), d in zip(
            self.physics, values, self._real(delta)[self.shape is not None :], strict=True
        ):
            for p, b, a, x in zip(space.parameters, before, after, d, strict=True):
                nominal, perturbed = (0.0, float(a - b)) if p.family == "com" else (float(b), float(a))
                rows.append(
                    {
                        "part": p.name,
                        "family": p.family,
                        "nominal": nominal,
                        "perturbed": perturbed,
                        "delta_percent": float(100 * x),
                    }
                )
        if self.latency is not None:
            rows += self.latency.table(self.split(delta)[-1])
        for row, name in zip(rows, self.names, strict=True):
            row["part"] = name
        return rows


def perturbation_space(
    robot: str | Robot, attack: str, eps: float = 0.05, *, keep_clearance: bool = True, render_assets: bool = True
):
    """The space of an attack name: :class:`~torchrl_abs.morphology.BodyShapeSpace` for a shape kind
    (``keep_clearance`` is its), :class:`PhysicsSpace` for one physics family, :class:`PerturbationSpace`
    for several, for a family with its own bound (``"mass=0.2"``) or with latency. ``render_assets=False``:
    the bodies it builds carry no textures (simulated, never drawn: :func:`torchrl_abs.mjcf.drop_render_assets`)."""
    parsed = parse_attack(attack)
    family, single = parsed[0][0], len(parsed) == 1 and parsed[0][1] is None
    r = {"render_assets": render_assets}
    if single and family in SHAPE_KINDS:
        return BodyShapeSpace(robot, family, eps, keep_clearance=keep_clearance, **r)
    if single and family in PHYSICS_FAMILIES:
        return PhysicsSpace(robot, family, eps, **r)
    return PerturbationSpace(robot, attack, eps, **r)
