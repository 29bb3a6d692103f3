"""Deploy contracts: how a deployed policy meets its robot, as data.

A contract says what the people who deploy a policy know and what a MuJoCo loop needs to run it as
they do: the model file and its input/output, the robot's MJCF, a joint table in the policy's order
(which MJCF joint each action and observation entry belongs to, which actuator it drives, the gains,
the default angle, the action's scale / offset / clip), how an action becomes physics (torque PD at
every physics step, or MuJoCo position actuators), the timing (physics dt, decimation, when the
policy is first called), the observation as an ordered list of terms with their scale, clip and
history, the command, the gait phase, the initial state, the fall rule and the episode length.

A contract is a YAML file (schema version 1, every field in ``docs/contracts.md``), loaded with
:func:`load_contract`; its paths are relative to the file. ``read:`` fills the fields from the files
people already have, and the file's own fields override what the reader produced:

- ``format: unitree_rl_lab`` / ``unitree_rl_mjlab``: an Isaac Lab / mjlab ``deploy.yaml``
  (:func:`read_unitree_rl_lab`; its one ``!!python/object/apply:builtins.slice`` tag is read by a safe
  loader that knows that tag and nothing else);
- ``format: unitree_rl_gym``: a ``deploy/deploy_mujoco/configs/<robot>.yaml`` (:func:`read_unitree_rl_gym`);
- MuJoCo Playground keeps its constants in ``play_*_joystick.py``: the package ships one contract per
  Playground robot (:func:`shipped_contract`), to copy for a new one.

Every mistake is found before anything runs and named by its field: ``joints[3].name: no joint
'left_knee' in scene.xml (its hinge joints: ...)``; ``observation: the terms add up to 93 entries, the
policy's input 'obs' has 96``.
"""

from __future__ import annotations

import dataclasses
import difflib
import hashlib
import importlib
import math
import os
import re
from dataclasses import dataclass, field

import mujoco
import yaml

from torchrl_abs.mjcf import drop_missing_meshes, missing_meshes, missing_meshes_error

__all__ = [
    "ACTUATIONS",
    "CONTRACT_FORMATS",
    "OBS_TERMS",
    "SHIPPED_CONTRACTS",
    "Contract",
    "ContractError",
    "GaitPhase",
    "JointSpec",
    "ObsTerm",
    "contract_from_dict",
    "load_contract",
    "looks_like_contract",
    "read_unitree_rl_gym",
    "read_unitree_rl_lab",
    "shipped_contract",
]

#: how an action becomes physics: ``torque_pd`` (``tau = kp (target - q) - kd dq`` at every physics step,
#: written to motor actuators: unitree_rl_gym, unitree_mujoco) or ``position`` (``ctrl = target`` of
#: MuJoCo position actuators, whose gains are the MJCF's: mjlab, MuJoCo Playground)
ACTUATIONS = ("torque_pd", "position")
#: when the policy is first called after a reset: ``immediate`` (Isaac Lab's deploy: the first
#: observation is the initial state), ``after_decimation`` (legged_gym's loop: ``decimation`` physics
#: steps towards the default angles, then the first observation) or ``mjcb_control`` (Playground's: the
#: policy runs in MuJoCo's control callback on every ``decimation``-th call, so the first action comes
#: after ``decimation - 1`` physics steps with the keyframe's ``ctrl``)
FIRST_CALLS = ("immediate", "after_decimation", "mjcb_control")
#: observation terms (Isaac Lab's names), what each reads and its size (n: the joints)
OBS_TERMS = {
    "base_ang_vel": "the base's angular velocity in its frame: the free joint's qvel[3:6] (source qvel) or a gyro "
    "(source sensor:NAME) (3)",
    "base_lin_vel": "the base's linear velocity in its frame: a velocimeter (source sensor:NAME) or the free "
    "joint's velocity rotated into the base frame (source qvel) (3)",
    "projected_gravity": "gravity's direction in the base frame: from the free joint's quaternion (source base) "
    "or a site's frame (source site:NAME) (3)",
    "velocity_commands": "the command (vx, vy, yaw rate) (3)",
    "joint_pos_rel": "joint angles minus the default angles, in policy order (n)",
    "joint_pos": "joint angles, in policy order (n)",
    "joint_vel_rel": "joint velocities, in policy order (n)",
    "last_action": "the policy's previous action (n)",
    "gait_phase": "the gait clock of `gait` (2 or 2 x feet)",
}
#: contract readers (``read: {format: ...}``)
CONTRACT_FORMATS = ("unitree_rl_lab", "unitree_rl_mjlab", "unitree_rl_gym", "mjcf_actuators")
#: the gait clocks: legged_gym's ``sin, cos`` of ``(t % period) / period`` (t: physics time since the
#: episode started), Playground's per-foot phases advanced by ``2 pi f ctrl_dt`` per policy call,
#: wrapped to ``[-pi, pi)``, observed as ``cos`` of every foot then ``sin`` of every foot
GAIT_STYLES = ("legged_gym", "playground")
#: the arithmetic of the deploy: ``float32`` (a C++ deploy: the state read into floats, every term and
#: the action computed in float32), ``float32_constants`` (legged_gym's numpy loop: the yaml's arrays in
#: float32, the arithmetic in float64 with them upcast) or ``float64`` (Playground: everything float64);
#: the observation is float32 in the end in all three
PRECISIONS = ("float32", "float32_constants", "float64")
#: where an episode starts (:class:`Contract` ``start``)
STARTS = ("mjcf", "default", "keyframe")
#: the contracts shipped with the package (``torchrl_abs/assets/contracts/<name>.yaml``)
SHIPPED_CONTRACTS = (
    "unitree-rl-lab-g1",
    "unitree-rl-mjlab-g1",
    "playground-g1",
    "playground-go1",
    "playground-t1",
    "playground-berkeley-humanoid",
)
SCHEMA_VERSION = 1


class ContractError(ValueError):
    """A contract that cannot run: the message names the field and what the files have."""


def _err(where: str, what: str) -> ContractError:
    return ContractError(f"{where}: {what}")


@dataclass(frozen=True)
class JointSpec:
    """One entry of the policy's action and joint observations, in policy order.

    Args:
        name: the MJCF joint (a hinge or slide) it observes and actuates.
        actuator: the MJCF actuator its action drives (default: the one actuator on ``name``).
        default: the default angle (rad): ``joint_pos_rel`` is ``q - default``.
        kp, kd: the PD gains of ``torque_pd`` (with ``position`` they are checked against the actuator's).
        effort: torque limit of ``torque_pd`` (``tau`` clipped to ``[-effort, effort]``; ``None``: the
            actuator's ``ctrlrange`` alone, as MuJoCo clamps it).
        armature: rotor inertia written to the joint before the run (``None``: the MJCF's).
        action_scale, action_offset: ``target = action * scale + offset`` (``offset`` ``None``: ``default``).
        action_clip: the raw action clipped to ``[lo, hi]`` before it is scaled (legged_gym's
            ``clip_actions``; ``None``: not clipped).
        target_clip: the target ``action * scale + offset`` clipped to ``[lo, hi]`` (Isaac Lab's
            ``JointPositionAction`` ``clip``; ``None``: not clipped).
    """

    name: str
    actuator: str | None = None
    default: float = 0.0
    kp: float | None = None
    kd: float | None = None
    effort: float | None = None
    armature: float | None = None
    action_scale: float = 1.0
    action_offset: float | None = None
    action_clip: tuple[float, float] | None = None
    target_clip: tuple[float, float] | None = None


@dataclass(frozen=True)
class ObsTerm:
    """One term of the observation (:data:`OBS_TERMS`), in the policy's order.

    Args:
        term: its name.
        source: where it is read (``qvel``, ``base``, ``sensor:NAME``, ``site:NAME``; ``None``: the term's
            default: ``qvel`` for velocities, ``base`` for gravity).
        scale: one number or one per element; applied after the clip (Isaac Lab's order).
        clip: ``[lo, hi]`` (or one number ``c``: ``[-c, c]``); ``None``: not clipped.
        history: how many steps the policy sees (oldest first; the history of every term starts full
            of the first observation, as Isaac Lab's circular buffer).
        mask: joints whose entries are zeroed (Booster T1's head in Playground), by name.
    """

    term: str
    source: str | None = None
    scale: float | tuple[float, ...] = 1.0
    clip: tuple[float, float] | None = None
    history: int = 1
    mask: tuple[str, ...] = ()


@dataclass(frozen=True)
class GaitPhase:
    """The gait clock of a ``gait_phase`` term (:data:`GAIT_STYLES`).

    Args:
        style: ``legged_gym`` or ``playground``.
        period: legged_gym's period (s).
        frequency: Playground's gait frequency (Hz).
        offsets: Playground's initial phase of each foot (rad).
        stand_below: Playground's T1: below this command norm every foot's phase reads ``pi``.
    """

    style: str = "legged_gym"
    period: float = 0.8
    frequency: float = 1.5
    offsets: tuple[float, ...] = (0.0, math.pi)
    stand_below: float | None = None

    @property
    def size(self) -> int:
        return 2 if self.style == "legged_gym" else 2 * len(self.offsets)


@dataclass(frozen=True)
class Contract:
    """A deploy contract (module docstring); build it with :func:`load_contract` or
    :func:`contract_from_dict`, which check every field.

    Args:
        name: the robot's registry name.
        mjcf: path of the scene's MJCF (absolute once loaded).
        policy: policy spec (``onnx:PATH``, ``torchscript:PATH``; a bare path by its extension).
        input_name, output_name: the ONNX tensors (``None``: read from the file).
        actuation: :data:`ACTUATIONS`.
        physics_dt: the physics step (s), written to the model's timestep (``None``: the MJCF's).
        decimation: physics steps per policy step.
        first_call: :data:`FIRST_CALLS`.
        joints: the joint table, in policy order.
        observation: the terms, in policy order.
        command: the command ``(vx, vy, yaw rate)`` held for the whole episode.
        gait: the gait clock of a ``gait_phase`` term.
        keyframe: the MJCF keyframe of ``start: keyframe`` (name or index), whose ``ctrl`` is also the
            initial ctrl of ``first_call: mjcb_control``.
        start: where an episode starts (:data:`STARTS`): ``mjcf`` (the MJCF's pose: legged_gym's deploy),
            ``default`` (the MJCF's base pose, the table's joints at their default angles) or ``keyframe``;
            ``None``: ``keyframe`` when there is one, else ``default``.
        precision: the deploy's arithmetic (:data:`PRECISIONS`), so that the observation matches the
            deploy's to the last bit.
        min_base_height: the fall height of the base (m); ``None``: 58% of its standing height.
        max_tilt: the fall tilt of the base (rad).
        links: the links the body-shape attack rescales, as ``{body: display name}`` (empty: found
            from the kinematic tree, :func:`torchrl_abs.robots.legs.find_leg_links`).
        missing_meshes: ``error`` or ``drop`` (:mod:`torchrl_abs.mjcf`).
        source: the contract file (``None``: built in Python).
        read_file: the file its reader read (``None``: none).
    """

    name: str
    mjcf: str
    policy: str
    joints: tuple[JointSpec, ...]
    observation: tuple[ObsTerm, ...]
    actuation: str = "torque_pd"
    input_name: str | None = None
    output_name: str | None = None
    physics_dt: float | None = None
    decimation: int = 4
    first_call: str = "after_decimation"
    command: tuple[float, float, float] = (0.5, 0.0, 0.0)
    gait: GaitPhase | None = None
    keyframe: str | int | None = None
    start: str | None = None
    precision: str = "float32"
    min_base_height: float | None = None
    max_tilt: float = 1.0
    links: dict[str, str] = field(default_factory=dict)
    missing_meshes: str = "error"
    source: str | None = None
    read_file: str | None = None

    @property
    def num_joints(self) -> int:
        return len(self.joints)

    def digest(self) -> str:
        """sha256 of the files this contract was read from (the contract file, the file its reader read,
        the MJCF) and of its fields: a run records it, and a resumed run refuses a robot that changed."""
        h = hashlib.sha256(repr(dataclasses.replace(self, source=None, read_file=None)).encode())
        for path in (self.source, self.read_file, self.mjcf):
            if path is not None and os.path.isfile(path):
                with open(path, "rb") as f:
                    h.update(hashlib.sha256(f.read()).digest())
        return h.hexdigest()

    def term_size(self, term: ObsTerm) -> int:
        """Entries of one observation term at one step."""
        if term.term in ("joint_pos_rel", "joint_pos", "joint_vel_rel", "last_action"):
            return self.num_joints
        if term.term == "gait_phase":
            return (self.gait or GaitPhase()).size
        return 3

    @property
    def obs_size(self) -> int:
        """The policy's input size that the terms add up to."""
        return sum(self.term_size(t) * t.history for t in self.observation)

    def policy_spec(self) -> str:
        """The policy as a ``--policy`` spec."""
        return self.policy

    def describe(self) -> str:
        """One paragraph: the convention in words."""
        terms = ", ".join(f"{t.term}{f' x{t.history}' if t.history > 1 else ''}" for t in self.observation)
        return (
            f"{self.name}: {self.num_joints} joints, {self.actuation}, physics dt {self.physics_dt} s x "
            f"{self.decimation}, first call {self.first_call}; observation ({self.obs_size}) = {terms}"
        )


# ---------------------------------------------------------------------------------------------- parsing
def _num(where: str, value, *, positive: bool = False, allow_none: bool = False):
    if value is None and allow_none:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(float(value)):
        raise _err(where, f"must be a finite number, got {value!r}")
    if positive and not value > 0:
        raise _err(where, f"must be > 0, got {value!r}")
    return float(value)


def _pair(where: str, value, *, symmetric_scalar: bool = True):
    if value is None:
        return None
    if isinstance(value, int | float) and not isinstance(value, bool) and symmetric_scalar:
        c = _num(where, value, positive=True)
        return (-c, c)
    if not isinstance(value, list | tuple) or len(value) != 2:
        raise _err(where, f"must be [lo, hi] or null, got {value!r}")
    lo, hi = (_num(f"{where}[{i}]", v) for i, v in enumerate(value))
    if not lo < hi:
        raise _err(where, f"must have lo < hi, got {value!r}")
    return (lo, hi)


def _choice(where: str, value, choices) -> str:
    if value not in choices:
        raise _err(where, f"must be one of {list(choices)}, got {value!r}")
    return value


def _keys(where: str, d: dict, allowed) -> None:
    if not isinstance(d, dict):
        raise _err(where, f"must be a mapping, got {type(d).__name__}")
    extra = sorted(set(d) - set(allowed))
    if extra:
        raise _err(where, f"unknown field(s) {extra}; the fields are {sorted(allowed)}")


_JOINT_FIELDS = {f.name for f in dataclasses.fields(JointSpec)}
_TERM_FIELDS = {f.name for f in dataclasses.fields(ObsTerm)}
_GAIT_FIELDS = {f.name for f in dataclasses.fields(GaitPhase)}
_TOP_FIELDS = {f.name for f in dataclasses.fields(Contract)} - {"source"} | {"contract", "read", "joint_defaults"}


def _joint(where: str, d) -> JointSpec:
    if isinstance(d, str):
        d = {"name": d}
    _keys(where, d, _JOINT_FIELDS)
    if not isinstance(d.get("name"), str) or not d["name"]:
        raise _err(f"{where}.name", f"must be the MJCF joint's name, got {d.get('name')!r}")
    if d.get("actuator") is not None and not isinstance(d["actuator"], str):
        raise _err(f"{where}.actuator", f"must be an actuator's name or null, got {d['actuator']!r}")
    kw = {"name": d["name"], "actuator": d.get("actuator")}
    for k in ("default", "action_scale"):
        if k in d:
            kw[k] = _num(f"{where}.{k}", d[k])
    for k in ("kp", "kd", "effort", "armature", "action_offset"):
        if d.get(k) is not None:
            kw[k] = _num(f"{where}.{k}", d[k], positive=k == "effort")
    for k in ("kp", "kd", "armature"):
        if kw.get(k) is not None and kw[k] < 0:
            raise _err(f"{where}.{k}", f"must be >= 0, got {kw[k]!r}")
    kw["action_clip"] = _pair(f"{where}.action_clip", d.get("action_clip"))
    kw["target_clip"] = _pair(f"{where}.target_clip", d.get("target_clip"), symmetric_scalar=False)
    return JointSpec(**kw)


def _term(where: str, d, n: int) -> ObsTerm:
    if isinstance(d, str):
        d = {"term": d}
    _keys(where, d, _TERM_FIELDS)
    term = _choice(f"{where}.term", d.get("term"), OBS_TERMS)
    kw: dict = {"term": term}
    source = d.get("source")
    if source is not None:
        ok = {
            "base_ang_vel": ("qvel", "sensor:"),
            "base_lin_vel": ("qvel", "sensor:"),
            "projected_gravity": ("base", "site:"),
        }.get(term)
        if ok is None or not (source == ok[0] or (source.startswith(ok[1]) and len(source) > len(ok[1]))):
            allowed = f"{ok[0]!r} or '{ok[1]}NAME'" if ok else "none (the term has one source)"
            raise _err(f"{where}.source", f"for {term} must be {allowed}, got {source!r}")
        kw["source"] = source
    scale = d.get("scale", 1.0)
    if isinstance(scale, list | tuple):
        kw["scale"] = tuple(_num(f"{where}.scale[{i}]", v) for i, v in enumerate(scale))
    else:
        kw["scale"] = _num(f"{where}.scale", scale)
    kw["clip"] = _pair(f"{where}.clip", d.get("clip"))
    history = d.get("history", 1)
    if isinstance(history, bool) or not isinstance(history, int) or history < 1:
        raise _err(f"{where}.history", f"must be an int >= 1, got {history!r}")
    kw["history"] = history
    mask = d.get("mask", ())
    if not isinstance(mask, list | tuple) or not all(isinstance(m, str) for m in mask):
        raise _err(f"{where}.mask", f"must be a list of joint names, got {mask!r}")
    if mask and term not in ("joint_pos_rel", "joint_pos", "joint_vel_rel"):
        raise _err(f"{where}.mask", f"is for the joint terms, not {term}")
    kw["mask"] = tuple(mask)
    return ObsTerm(**kw)


def _gait(where: str, d) -> GaitPhase | None:
    if d is None:
        return None
    _keys(where, d, _GAIT_FIELDS)
    kw: dict = {"style": _choice(f"{where}.style", d.get("style", "legged_gym"), GAIT_STYLES)}
    for k in ("period", "frequency"):
        if k in d:
            kw[k] = _num(f"{where}.{k}", d[k], positive=True)
    if "offsets" in d:
        if not isinstance(d["offsets"], list | tuple) or not d["offsets"]:
            raise _err(f"{where}.offsets", f"must be a list of phases (rad), got {d['offsets']!r}")
        kw["offsets"] = tuple(_num(f"{where}.offsets[{i}]", v) for i, v in enumerate(d["offsets"]))
    if d.get("stand_below") is not None:
        kw["stand_below"] = _num(f"{where}.stand_below", d["stand_below"], positive=True)
    return GaitPhase(**kw)


def _path(where: str, value, folder: str) -> str:
    if not isinstance(value, str) or not value:
        raise _err(where, f"must be a path, got {value!r}")
    path = os.path.expanduser(value)
    return os.path.normpath(path if os.path.isabs(path) else os.path.join(folder, path))


def _policy(where: str, value, folder: str) -> str:
    if not isinstance(value, str) or not value:
        raise _err(where, f"must be a policy file or spec (onnx:PATH, torchscript:PATH), got {value!r}")
    m = re.match(r"^([a-z_]+):(.*)$", value)
    kind, rest = (m.group(1), m.group(2)) if m and len(m.group(1)) > 1 else (None, value)
    path, _, options = rest.partition("?")
    if kind is None:
        kind = {".onnx": "onnx", ".pt": "torchscript", ".jit": "torchscript"}.get(os.path.splitext(path)[1])
        if kind is None:
            raise _err(where, f"{value!r}: say its kind (onnx:PATH or torchscript:PATH); the extension does not")
    resolved = _path(where, path, folder)
    if not os.path.isfile(resolved):
        raise _err(where, f"no policy file {resolved}")
    return f"{kind}:{resolved}" + (f"?{options}" if options else "")


def contract_from_dict(
    d: dict, *, folder: str = ".", source: str | None = None, check: bool = True, missing_meshes: str | None = None
) -> Contract:
    """A :class:`Contract` from a contract file's mapping (``folder``: what its relative paths are
    relative to); ``read:`` runs its reader first, the mapping's own fields override. ``check``: also
    check it against the MJCF and the policy file (:func:`check_contract`)."""
    _keys("contract", d, _TOP_FIELDS)
    version = d.get("contract", SCHEMA_VERSION)
    if version != SCHEMA_VERSION:
        raise _err("contract", f"schema version must be {SCHEMA_VERSION}, got {version!r}")
    base: dict = {}
    if d.get("read") is not None:
        base = _read(d["read"], folder)
    if missing_meshes is not None:  # the caller's stand-in rule over the file's
        d = {**d, "missing_meshes": missing_meshes}
    step_dt = base.pop("_step_dt", None)
    ranges = base.pop("_command_ranges", None)
    merged = _merged(d, base, folder)
    name = merged["name"]
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9_.-]*", name):
        raise _err("name", f"must be a registry name (letters, digits, - _ .), got {name!r}")
    mjcf = merged["mjcf"] if base.get("mjcf") is merged["mjcf"] else _path("mjcf", merged["mjcf"], folder)
    if not os.path.isfile(mjcf):
        raise _err("mjcf", f"no MJCF file {mjcf}")
    policy = _policy_of(merged, base, folder)
    joints = _joint_table(merged, mjcf, step_dt)
    terms = merged["observation"]
    if not isinstance(terms, list | tuple) or not terms:
        raise _err("observation", f"must be a non-empty list of terms ({sorted(OBS_TERMS)})")
    terms = tuple(
        t if isinstance(t, ObsTerm) else _term(f"observation[{i}]", t, len(joints)) for i, t in enumerate(terms)
    )
    kw: dict = dict(name=name, mjcf=mjcf, policy=policy, joints=joints, observation=terms, source=source)
    if d.get("read") is not None:
        kw["read_file"] = _path("read.file", d["read"].get("file"), folder) if d["read"].get("file") else None
    kw.update(_settings(merged, terms, ranges))
    _check_terms(kw, terms, [j.name for j in joints])
    contract = Contract(**kw)
    if check:
        model = check_contract(contract)
        if contract.physics_dt is None:
            contract = dataclasses.replace(contract, physics_dt=float(model.opt.timestep))
    return contract


def _merged(d: dict, base: dict, folder: str) -> dict:
    """The reader's fields under the mapping's own, the joint defaults spread over the joint table
    (or the table read from the MJCF's actuators), the required fields checked."""
    by_actuators = base.pop("_actuators", None)
    merged = {**base, **{k: v for k, v in d.items() if k not in ("contract", "read", "joint_defaults")}}
    if d.get("joint_defaults") is not None:  # fields every joint of the table has unless it says otherwise
        _keys("joint_defaults", d["joint_defaults"], _JOINT_FIELDS - {"name", "actuator"})
        if isinstance(merged.get("joints"), list | tuple):
            merged["joints"] = [
                {**d["joint_defaults"], **({"name": j} if isinstance(j, str) else j)} for j in merged["joints"]
            ]
    if by_actuators is not None and merged.get("joints") is None:
        if not isinstance(merged.get("mjcf"), str):
            raise _err("mjcf", "is required")
        model = _plain_model(_path("mjcf", merged["mjcf"], folder), merged.get("missing_meshes", "error"))
        merged["joints"] = _actuator_joints(model, by_actuators, d.get("joint_defaults") or {})
    for k in ("name", "mjcf", "policy", "joints", "observation"):
        if merged.get(k) is None:
            raise _err(k, "is required" + (" (the reader did not give it)" if base else ""))
    return merged


def _policy_of(merged: dict, base: dict, folder: str) -> str:
    """The policy spec, with the ONNX output to run (``output_name`` and ``?output=`` agreeing);
    fills ``merged["output_name"]`` from the spec's."""
    policy = merged["policy"]
    policy = policy if base.get("policy") is policy else _policy("policy", policy, folder)
    given = dict(p.split("=", 1) for p in policy.partition("?")[2].split("&") if "=" in p)
    out_name = merged.get("output_name")
    if out_name is not None and given.get("output", out_name) != out_name:
        raise _err("output_name", f"{out_name!r} and the policy's ?output={given['output']} disagree")
    if out_name is not None and "output" not in given and policy.startswith("onnx:"):
        policy += ("&" if "?" in policy else "?") + f"output={out_name}"  # the loader runs that output
    if out_name is None and "output" in given:
        merged["output_name"] = given["output"]
    return policy


def _joint_table(merged: dict, mjcf: str, step_dt: float | None) -> tuple[JointSpec, ...]:
    """The joint table in policy order (``#i`` names resolved through the MJCF's actuators); fills
    ``merged["decimation"]`` from a reader's ``step_dt`` where the mapping does not give it."""
    joints = merged["joints"]
    if not isinstance(joints, list | tuple) or not joints:
        raise _err("joints", "must be a non-empty list, in policy order")
    by_index = [j for j in joints if isinstance(j, dict) and str(j.get("name", "")).startswith("#")]
    if by_index or (step_dt is not None and "decimation" not in merged):
        model = _plain_model(mjcf, merged.get("missing_meshes", "error"))
        if by_index:
            joints = [_name_by_actuator(j, model) if j in by_index else j for j in joints]
        if step_dt is not None and "decimation" not in merged:
            dt = merged.get("physics_dt") or float(model.opt.timestep)
            dec = round(step_dt / dt)
            if dec < 1 or abs(dec * dt - step_dt) > 1e-9:
                raise _err(
                    "decimation",
                    f"the deploy's step_dt {step_dt} is not a whole number of physics steps of {dt}: give decimation "
                    "and physics_dt",
                )
            merged["decimation"] = dec
    joints = tuple(j if isinstance(j, JointSpec) else _joint(f"joints[{i}]", j) for i, j in enumerate(joints))
    names = [j.name for j in joints]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise _err("joints", f"name joint(s) {dup} more than once")
    return joints


def _settings(merged: dict, terms: tuple, ranges) -> dict:
    """The contract's scalar fields (actuation, tensors, timing, command, gait, start, precision,
    fall rule, links, meshes), each checked."""
    kw: dict = {"actuation": _choice("actuation", merged.get("actuation", "torque_pd"), ACTUATIONS)}
    for k in ("input_name", "output_name"):
        if merged.get(k) is not None:
            if not isinstance(merged[k], str):
                raise _err(k, f"must be a tensor name or null, got {merged[k]!r}")
            kw[k] = merged[k]
    kw["physics_dt"] = _num("physics_dt", merged.get("physics_dt"), positive=True, allow_none=True)
    dec = merged.get("decimation", 4)
    if isinstance(dec, bool) or not isinstance(dec, int) or dec < 1:
        raise _err("decimation", f"must be an int >= 1 (physics steps per policy step), got {dec!r}")
    kw["decimation"] = dec
    kw["first_call"] = _choice("first_call", merged.get("first_call", "after_decimation"), FIRST_CALLS)
    command = merged.get("command", (0.5, 0.0, 0.0))
    if not isinstance(command, list | tuple) or len(command) != 3:
        raise _err("command", f"must be [vx, vy, yaw rate], got {command!r}")
    kw["command"] = tuple(_num(f"command[{i}]", v) for i, v in enumerate(command))
    for i, (v, r) in enumerate(zip(kw["command"], ranges or (), strict=False)):
        if not r[0] <= v <= r[1]:  # the deploy would clamp it: its policy never saw this command
            axis = ("lin_vel_x", "lin_vel_y", "ang_vel_z")[i]
            raise _err(f"command[{i}]", f"{v:g} is outside the deploy's {axis} range {r} (its deploy clamps it there)")
    gait = merged.get("gait")
    kw["gait"] = gait if isinstance(gait, GaitPhase) or gait is None else _gait("gait", gait)
    if any(t.term == "gait_phase" for t in terms) and kw["gait"] is None:
        kw["gait"] = GaitPhase()
    if kw["gait"] is not None and not any(t.term == "gait_phase" for t in terms):
        raise _err("gait", "is the clock of a gait_phase term, and the observation has none")
    key = merged.get("keyframe")
    if key is not None and (isinstance(key, bool) or not isinstance(key, str | int)):
        raise _err("keyframe", f"must be a keyframe's name or index, or null, got {key!r}")
    kw["keyframe"] = key
    start = merged.get("start")
    kw["start"] = ("keyframe" if key is not None else "default") if start is None else _choice("start", start, STARTS)
    if kw["start"] == "keyframe" and key is None:
        raise _err("start", "keyframe needs the contract's keyframe")
    kw["precision"] = _choice("precision", merged.get("precision", "float32"), PRECISIONS)
    kw["min_base_height"] = _num("min_base_height", merged.get("min_base_height"), positive=True, allow_none=True)
    kw["max_tilt"] = _num("max_tilt", merged.get("max_tilt", 1.0), positive=True)
    links = merged.get("links") or {}
    if not isinstance(links, dict) or not all(isinstance(k, str) and isinstance(v, str) for k, v in links.items()):
        raise _err("links", f"must map body names to display names, got {links!r}")
    kw["links"] = dict(links)
    kw["missing_meshes"] = _choice("missing_meshes", merged.get("missing_meshes", "error"), ("error", "drop"))
    return kw


def _check_terms(kw: dict, terms: tuple, names: list[str]) -> None:
    """Per-entry scales that match their term's size, masks that name joints of the table."""
    for i, t in enumerate(terms):
        if isinstance(t.scale, tuple) and len(t.scale) != Contract(**kw).term_size(t):
            raise _err(
                f"observation[{i}].scale",
                f"has {len(t.scale)} entries; {t.term} has {Contract(**kw).term_size(t)} (or give one number)",
            )
        unknown = sorted(set(t.mask) - set(names))
        if unknown:
            raise _err(f"observation[{i}].mask", f"joint(s) {unknown} are not in the joint table")


def load_contract(
    path: str | os.PathLike,
    *,
    root: str | os.PathLike | None = None,
    missing_meshes: str | None = None,
    check: bool = True,
) -> Contract:
    """The contract of a YAML file (paths in it relative to the file, or to ``root``: a shipped
    contract read against your folder); :class:`ContractError` naming the field for anything wrong,
    before anything runs."""
    path = os.path.abspath(os.path.expanduser(os.fspath(path)))
    folder = os.path.dirname(path) if root is None else os.path.abspath(os.path.expanduser(os.fspath(root)))
    if root is not None and not os.path.isdir(folder):
        raise ContractError(f"root: {folder} is not a folder")
    if not os.path.isfile(path):
        raise ContractError(f"contract: no file {path}")
    with open(path) as f:
        try:
            data = yaml.load(f, Loader=_SafeSliceLoader)
        except yaml.YAMLError as e:
            raise ContractError(f"contract {path}: not YAML ({e})") from None
    if not isinstance(data, dict):
        raise ContractError(f"contract {path}: must be a mapping of fields, got {type(data).__name__}")
    try:
        return contract_from_dict(data, folder=folder, source=path, check=check, missing_meshes=missing_meshes)
    except ContractError as e:
        raise ContractError(f"contract {path}: {e}") from None


def looks_like_contract(path) -> bool:
    """Whether ``path`` names a contract file (a ``.yaml`` / ``.yml`` file) rather than a folder."""
    return isinstance(path, str | os.PathLike) and os.fspath(path).endswith((".yaml", ".yml"))


def shipped_contract(name: str) -> str:
    """The path of a contract shipped with the package (:data:`SHIPPED_CONTRACTS`): copy it beside your
    files (its paths are relative to it) or load it with ``root=``."""
    if name not in SHIPPED_CONTRACTS:
        raise ValueError(f"contract must be one of {list(SHIPPED_CONTRACTS)}, got {name!r}")
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    return os.path.join(here, "assets", "contracts", name.replace("-", "_") + ".yaml")


# ---------------------------------------------------------------------------------------------- checks
def _hinges(model) -> list[str]:
    return [
        model.joint(j).name
        for j in range(model.njnt)
        if int(model.jnt_type[j]) in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
    ]


def _listing(names, limit: int = 12) -> str:
    names = list(names)
    return ", ".join(names[:limit]) + (f", ... ({len(names)} in all)" if len(names) > limit else "")


def _plain_model(mjcf: str, missing: str, edit=None):
    """The MJCF compiled with the stand-in for missing meshes (and ``edit`` of its spec)."""
    spec = mujoco.MjSpec.from_file(mjcf)
    gone = missing_meshes(spec)
    if gone:
        if missing != "drop":
            raise missing_meshes_error(f"mjcf ({mjcf})", gone, None)
        drop_missing_meshes(spec, gone)
    if edit is not None:
        edit(spec)
    try:
        return spec.compile()
    except ValueError as e:
        raise _err("mjcf", f"{mjcf} does not compile: {e}") from None


def _actuator_joints(model, key, defaults: dict) -> list[dict]:
    """:func:`read_mjcf_actuators`'s table of ``model``."""
    if key is not False:
        keys = [model.key(k).name for k in range(model.nkey)]
        if (isinstance(key, str) and key not in keys) or (isinstance(key, int) and not 0 <= key < model.nkey):
            raise _err("read.defaults_keyframe", f"no keyframe {key!r}; the model's keyframes: {keys or 'none'}")
        qpos = model.key(key).qpos
    out = []
    for a in range(model.nu):
        j = _name_by_actuator({"name": f"#{a}"}, model)
        if key is not False:
            j["default"] = float(qpos[model.jnt_qposadr[model.joint(j["name"]).id]])
        out.append({**defaults, **j})
    return out


def _name_by_actuator(joint: dict, model) -> dict:
    """A reader's joint ``#k`` (the joint of actuator k) named by the MJCF."""
    k = int(joint["name"][1:])
    if not 0 <= k < model.nu:
        raise _err("joints", f"the deploy file names actuator {k}; the MJCF has {model.nu} actuators")
    if model.actuator_trntype[k] != mujoco.mjtTrn.mjTRN_JOINT:
        raise _err("joints", f"actuator {k} ({model.actuator(k).name!r}) does not drive a joint")
    return {**joint, "name": model.joint(model.actuator_trnid[k, 0]).name, "actuator": model.actuator(k).name}


def compile_contract_model(contract: Contract):
    """The contract's MJCF compiled as the run compiles it (stand-in for missing meshes, timestep,
    armature), for the checks."""
    return _plain_model(contract.mjcf, contract.missing_meshes, edit=lambda spec: apply_to_spec(contract, spec))


def apply_to_spec(contract: Contract, spec) -> None:
    """What a contract writes into the robot's model: its physics dt and joints' armature."""
    if contract.physics_dt is not None:
        spec.option.timestep = contract.physics_dt
    for j in contract.joints:
        if j.armature is not None:
            joint = spec.joint(j.name)
            if joint is not None:
                joint.armature = j.armature


def check_contract(contract: Contract):
    """ContractError naming the field for each thing the MJCF or the policy file contradicts; returns
    the compiled model."""
    model = compile_contract_model(contract)
    if model.njnt < 1 or model.jnt_type[0] != mujoco.mjtJoint.mjJNT_FREE:
        raise _err("mjcf", f"{contract.mjcf}: the robot's first joint must be its free base joint")
    hinges = _hinges(model)
    acts = [model.actuator(a).name for a in range(model.nu)]
    for i, j in enumerate(contract.joints):
        if j.name not in hinges:
            close = difflib.get_close_matches(j.name, hinges, n=3)
            hint = f" (did you mean {', '.join(repr(c) for c in close)}?)" if close else ""
            raise _err(
                f"joints[{i}].name",
                f"no joint {j.name!r} in {os.path.basename(contract.mjcf)}{hint}; its joints: {_listing(hinges)}",
            )
        jid = model.joint(j.name).id
        if j.actuator is not None:
            if j.actuator not in acts:
                raise _err(
                    f"joints[{i}].actuator", f"no actuator {j.actuator!r}; the model's actuators: {_listing(acts)}"
                )
            aid = model.actuator(j.actuator).id
            if model.actuator_trntype[aid] != mujoco.mjtTrn.mjTRN_JOINT or model.actuator_trnid[aid, 0] != jid:
                raise _err(f"joints[{i}].actuator", f"actuator {j.actuator!r} does not drive joint {j.name!r}")
        else:
            on = [
                a
                for a in range(model.nu)
                if model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT and model.actuator_trnid[a, 0] == jid
            ]
            if len(on) != 1:
                raise _err(
                    f"joints[{i}].actuator", f"joint {j.name!r} has {len(on)} actuators; name the one its action drives"
                )
        if contract.actuation == "torque_pd" and (j.kp is None or j.kd is None):
            raise _err(
                f"joints[{i}].kp", f"torque_pd needs kp and kd for every joint; {j.name!r} has kp {j.kp}, kd {j.kd}"
            )
    if contract.actuation == "torque_pd":
        pos = [a for a in actuator_ids(contract, model) if model.actuator_biastype[a] != mujoco.mjtBias.mjBIAS_NONE]
        if pos:
            raise _err(
                "actuation",
                f"torque_pd writes torques, but actuator(s) {[acts[a] for a in pos]} are position servos (a bias "
                "term): use actuation: position",
            )
    else:
        servo = [a for a in actuator_ids(contract, model) if model.actuator_biastype[a] == mujoco.mjtBias.mjBIAS_NONE]
        if servo:
            raise _err(
                "actuation",
                f"position sets the targets of position actuators, but {[acts[a] for a in servo]} are motors: use "
                "actuation: torque_pd with kp and kd",
            )
    if contract.actuation == "position":  # the MJCF's servos act: a contract's gains must be theirs
        for i, (j, a) in enumerate(zip(contract.joints, actuator_ids(contract, model), strict=True)):
            if j.effort is not None:
                raise _err(f"joints[{i}].effort", "is for torque_pd; a position actuator's limit is its forcerange")
            gains = {"kp": float(model.actuator_gainprm[a, 0]), "kd": float(-model.actuator_biasprm[a, 2])}
            for name, actual in gains.items():
                given = getattr(j, name)
                if given is not None and abs(given - actual) > 0.05 * max(abs(actual), 1e-9):
                    raise _err(
                        f"joints[{i}].{name}",
                        f"{given:g}, but the position actuator {acts[a]!r} of joint {j.name!r} has {name} "
                        f"{actual:g}: with actuation position the MJCF's gains act (leave {name} out, or fix one)",
                    )
    if model.nu != contract.num_joints:
        raise _err(
            "joints",
            f"the model has {model.nu} actuators, the joint table drives {contract.num_joints}; actuators outside the "
            "table would hold ctrl 0",
        )
    for i, t in enumerate(contract.observation):
        src = t.source or ""
        if src.startswith("sensor:"):
            name = src[len("sensor:") :]
            sensors = [model.sensor(s).name for s in range(model.nsensor)]
            if name not in sensors:
                raise _err(f"observation[{i}].source", f"no sensor {name!r}; the model's sensors: {_listing(sensors)}")
            kind = {"base_ang_vel": mujoco.mjtSensor.mjSENS_GYRO, "base_lin_vel": mujoco.mjtSensor.mjSENS_VELOCIMETER}
            if t.term in kind and model.sensor(name).type[0] != kind[t.term]:
                need = "a gyro" if t.term == "base_ang_vel" else "a velocimeter"
                raise _err(f"observation[{i}].source", f"sensor {name!r} is not {need}, which {t.term} reads")
            if model.sensor(name).dim[0] != 3:
                raise _err(
                    f"observation[{i}].source",
                    f"sensor {name!r} has {model.sensor(name).dim[0]} entries, {t.term} needs 3",
                )
        if src.startswith("site:"):
            name = src[len("site:") :]
            sites = [model.site(s).name for s in range(model.nsite)]
            if name not in sites:
                raise _err(f"observation[{i}].source", f"no site {name!r}; the model's sites: {_listing(sites)}")
    if contract.keyframe is not None:
        keys = [model.key(k).name for k in range(model.nkey)]
        ok = contract.keyframe in keys if isinstance(contract.keyframe, str) else 0 <= contract.keyframe < model.nkey
        if not ok:
            raise _err("keyframe", f"no keyframe {contract.keyframe!r}; the model's keyframes: {keys or 'none'}")
    _check_policy(contract)
    return model


def actuator_ids(contract: Contract, model) -> list[int]:
    """The actuator each joint of the table drives, in policy order."""
    out = []
    for j in contract.joints:
        if j.actuator is not None:
            out.append(model.actuator(j.actuator).id)
            continue
        jid = model.joint(j.name).id
        out.append(
            next(
                a
                for a in range(model.nu)
                if model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT and model.actuator_trnid[a, 0] == jid
            )
        )
    return out


def _check_policy(contract: Contract) -> None:
    kind, _, rest = contract.policy.partition(":")
    path = rest.partition("?")[0]
    if kind != "onnx":
        return
    try:
        onnx = importlib.import_module("onnx")  # an optional extra
    except ImportError:
        raise _err("policy", 'an ONNX policy needs onnx and onnxruntime: pip install -e ".[onnx]"') from None
    try:
        model = onnx.load(path, load_external_data=False)
    except Exception as e:  # any failure to parse is "not an ONNX file"
        raise _err("policy", f"{path} is not an ONNX model ({type(e).__name__}: {e})") from None
    init = {t.name for t in model.graph.initializer}
    inputs = [t for t in model.graph.input if t.name not in init]
    names = [t.name for t in inputs]
    if contract.input_name is not None and contract.input_name not in names:
        raise _err("input_name", f"the model has no input {contract.input_name!r}; its inputs: {names}")
    tensor = next((t for t in inputs if t.name == (contract.input_name or names[0])), None) if inputs else None
    if tensor is not None:
        dims = [d.dim_value for d in tensor.type.tensor_type.shape.dim]
        if len(dims) == 2 and dims[1] > 0 and dims[1] != contract.obs_size:
            sizes = ", ".join(f"{t.term} {contract.term_size(t)} x {t.history}" for t in contract.observation)
            raise _err(
                "observation",
                f"the terms add up to {contract.obs_size} entries ({sizes}); the policy's input {tensor.name!r} has "
                f"{dims[1]}",
            )
    outputs = [t.name for t in model.graph.output]
    if contract.output_name is None and len(outputs) > 1:
        raise _err("output_name", f"the model has outputs {outputs}: name the one that is the action")
    if contract.output_name is not None and contract.output_name not in outputs:
        raise _err("output_name", f"the model has no output {contract.output_name!r}; its outputs: {outputs}")
    out = next((t for t in model.graph.output if t.name == (contract.output_name or outputs[0])), None)
    if out is not None:
        dims = [d.dim_value for d in out.type.tensor_type.shape.dim]
        if len(dims) == 2 and dims[1] > 0 and dims[1] != contract.num_joints:
            raise _err(
                "joints",
                f"the table has {contract.num_joints} joints; the policy's output {out.name!r} has {dims[1]} actions",
            )


# ---------------------------------------------------------------------------------------------- readers
class _SafeSliceLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` that also reads ``!!python/object/apply:builtins.slice [a, b, c]`` (the one
    Python tag of unitree_rl_lab's ``deploy.yaml``) as a slice, and nothing else of Python's tags."""


def _slice(loader, node):
    args = loader.construct_sequence(node)
    if len(args) > 3 or not all(a is None or isinstance(a, int) for a in args):
        raise yaml.constructor.ConstructorError(
            None, None, f"a slice takes up to 3 ints or nulls, got {args!r}", node.start_mark
        )
    return slice(*args)


_SafeSliceLoader.add_constructor("tag:yaml.org,2002:python/object/apply:builtins.slice", _slice)


def _read(d, folder: str) -> dict:
    _keys("read", d, {"format", "file", "actuation", "defaults_keyframe"})
    fmt = _choice("read.format", d.get("format"), CONTRACT_FORMATS)
    if fmt == "mjcf_actuators":
        return read_mjcf_actuators(d.get("defaults_keyframe"))
    path = _path("read.file", d.get("file"), folder)
    if not os.path.isfile(path):
        raise _err("read.file", f"no file {path}")
    if fmt == "unitree_rl_gym":
        return read_unitree_rl_gym(path)
    return read_unitree_rl_lab(path, actuation=d.get("actuation"), fmt=fmt)


def _yaml(path: str) -> dict:
    with open(path) as f:
        try:
            data = yaml.load(f, Loader=_SafeSliceLoader)
        except yaml.YAMLError as e:
            raise ContractError(f"read.file {path}: not YAML ({e})") from None
    if not isinstance(data, dict):
        raise ContractError(f"read.file {path}: must be a mapping, got {type(data).__name__}")
    return data


def read_mjcf_actuators(defaults_keyframe=None) -> dict:
    """The joint table of a policy whose actions are the MJCF's actuators in their order (MuJoCo
    Playground writes ``data.ctrl[:]``) and whose joint observations are ``qpos[7:]`` / ``qvel[6:]``:
    each actuator's joint, in actuator order, its default angle from the keyframe
    ``defaults_keyframe`` (Playground's ``model.keyframe("home").qpos[7:]``; ``None``: 0)."""
    if defaults_keyframe is not None and (
        isinstance(defaults_keyframe, bool) or not isinstance(defaults_keyframe, str | int)
    ):
        raise _err("read.defaults_keyframe", f"must be a keyframe's name or index, got {defaults_keyframe!r}")
    return {"_actuators": defaults_keyframe if defaults_keyframe is not None else False}


def read_unitree_rl_gym(path: str) -> dict:
    """The contract fields of unitree_rl_gym's ``deploy/deploy_mujoco/configs/<robot>.yaml``: torque PD
    at every physics step with ``kps`` / ``kds``, the 41 + ... entries of ``deploy_mujoco.py``'s
    observation (base angular velocity, projected gravity from the base quaternion, command, joint
    angles and velocities, last action, legged_gym's gait phase of period 0.8 s). The joints are the
    MJCF's actuated joints in actuator order (upstream writes ``d.ctrl[:]``): the fields ``mjcf`` and
    ``policy`` come from the contract file."""
    c = _yaml(path)
    try:
        kps, kds = [float(x) for x in c["kps"]], [float(x) for x in c["kds"]]
        default = [float(x) for x in c["default_angles"]]
        scale = float(c["action_scale"])
        cmd_scale = [float(x) for x in c["cmd_scale"]]
        fields = dict(
            physics_dt=float(c["simulation_dt"]),
            decimation=int(c["control_decimation"]),
            command=[float(x) for x in c["cmd_init"]],
        )
        ang, dof_pos, dof_vel = float(c["ang_vel_scale"]), float(c["dof_pos_scale"]), float(c["dof_vel_scale"])
    except (KeyError, TypeError, ValueError) as e:
        raise ContractError(f"read.file {path}: not a unitree_rl_gym deploy config ({type(e).__name__}: {e})") from None
    if not len(kps) == len(kds) == len(default):
        raise ContractError(
            f"read.file {path}: kps, kds and default_angles have {len(kps)}, {len(kds)}, {len(default)} entries"
        )
    joints = [
        {"name": f"#{i}", "default": default[i], "kp": kps[i], "kd": kds[i], "action_scale": scale}
        for i in range(len(default))
    ]
    return {
        **fields,
        "actuation": "torque_pd",
        "first_call": "after_decimation",
        "precision": "float32_constants",
        "start": "mjcf",
        "joints": joints,
        "observation": [
            {"term": "base_ang_vel", "scale": ang},
            {"term": "projected_gravity"},
            {"term": "velocity_commands", "scale": cmd_scale},
            {"term": "joint_pos_rel", "scale": dof_pos},
            {"term": "joint_vel_rel", "scale": dof_vel},
            {"term": "last_action"},
            {"term": "gait_phase"},
        ],
        "gait": {"style": "legged_gym", "period": 0.8},
    }


#: Isaac Lab term names of unitree_rl_lab / mjlab deploy files -> the contract's
_LAB_TERMS = {
    "base_ang_vel": "base_ang_vel",
    "base_lin_vel": "base_lin_vel",
    "projected_gravity": "projected_gravity",
    "velocity_commands": "velocity_commands",
    "generated_commands": "velocity_commands",
    "joint_pos_rel": "joint_pos_rel",
    "joint_pos": "joint_pos",
    "joint_vel_rel": "joint_vel_rel",
    "joint_vel": "joint_vel_rel",
    "last_action": "last_action",
    "actions": "last_action",
}


def _ranges(c: dict, where: str) -> list | None:
    """The deploy's command ranges (lin_vel_x, lin_vel_y, ang_vel_z), which its deploy clamps the command to."""
    r = ((c.get("commands") or {}).get("base_velocity") or {}).get("ranges")
    if not r:
        return None
    try:
        return [[float(v) for v in r[k]] for k in ("lin_vel_x", "lin_vel_y", "ang_vel_z")]
    except (KeyError, TypeError, ValueError):
        raise ContractError(
            f"{where}: commands.base_velocity.ranges must give lin_vel_x, lin_vel_y, ang_vel_z"
        ) from None


def read_unitree_rl_lab(path: str, *, actuation: str | None = None, fmt: str = "unitree_rl_lab") -> dict:
    """The contract fields of an Isaac Lab / mjlab export's ``deploy.yaml`` (unitree_rl_lab,
    unitree_rl_mjlab): ``joint_ids_map`` (policy order -> SDK order, which is the MJCF's actuator
    order), ``stiffness`` / ``damping`` in SDK order, ``default_joint_pos`` and the action's
    ``scale`` / ``offset`` / ``clip`` in policy order, ``step_dt``, and the observation terms in file
    order with their per-element ``scale``, ``clip`` and ``history_length``. The joints are named
    ``#k`` (the actuator of SDK index k) until the MJCF is read. ``actuation``: ``torque_pd``
    (default for ``unitree_rl_lab``: unitree_mujoco's motors) or ``position`` (default for
    ``unitree_rl_mjlab``: mjlab's position actuators). ``physics_dt`` and ``decimation`` are not in
    the file: give them in the contract (default: the MJCF's timestep and ``step_dt`` / timestep)."""
    c = _yaml(path)
    where = f"read.file {path}"
    try:
        ids = [int(x) for x in c["joint_ids_map"]]
        stiffness = [float(x) for x in c["stiffness"]]
        damping = [float(x) for x in c["damping"]]
        default = [float(x) for x in c["default_joint_pos"]]
        step_dt = float(c["step_dt"])
        action = c["actions"]["JointPositionAction"]
        observations = c["observations"]
    except (KeyError, TypeError, ValueError) as e:
        raise ContractError(f"{where}: not an Isaac Lab deploy.yaml ({type(e).__name__}: {e})") from None
    n = len(ids)
    if sorted(ids) != list(range(n)) or len(stiffness) != n or len(damping) != n or len(default) != n:
        raise ContractError(
            f"{where}: joint_ids_map ({n}) must be a permutation of 0..{n - 1} with as many stiffness "
            f"({len(stiffness)}), damping ({len(damping)}) and default_joint_pos ({len(default)}) entries"
        )

    def per_joint(key, fallback):
        v = action.get(key)
        if v is None:
            return [fallback(i) for i in range(n)]
        v = [float(x) for x in v] if isinstance(v, list) else [float(v)] * n
        if len(v) != n:
            raise ContractError(f"{where}: actions.JointPositionAction.{key} has {len(v)} entries, not {n}")
        return v

    scale = per_joint("scale", lambda i: 1.0)
    offset = per_joint("offset", lambda i: default[i])
    clip = action.get("clip")  # Isaac Lab clips the processed target: one [lo, hi] for all, or one per joint
    if clip is not None:
        pairs = clip if isinstance(clip, list) and clip and isinstance(clip[0], list) else [clip] * n
        if len(pairs) != n or not all(isinstance(p, list) and len(p) == 2 for p in pairs):
            raise ContractError(
                f"{where}: actions.JointPositionAction.clip must be [lo, hi] or {n} of them, got {clip!r}"
            )
    joints = [
        {
            "name": f"#{ids[i]}",
            "default": default[i],
            "kp": stiffness[ids[i]],
            "kd": damping[ids[i]],
            "action_scale": scale[i],
            "action_offset": offset[i],
            **({"target_clip": [float(x) for x in pairs[i]]} if clip is not None else {}),
        }
        for i in range(n)
    ]
    terms = []
    for key, t in observations.items():
        if key not in _LAB_TERMS:
            raise ContractError(
                f"{where}: observations.{key} is not a term the contract knows ({sorted(_LAB_TERMS)}): write the "
                "contract's observation by hand"
            )
        t = t or {}
        params = t.get("params") or {}
        if set(params) - {"command_name"}:
            raise ContractError(
                f"{where}: observations.{key}.params {params!r} is more than the contract reads (a term over all "
                "joints, the command): write that term by hand in the contract's observation"
            )
        s = t.get("scale")
        terms.append(
            {
                "term": _LAB_TERMS[key],
                "scale": 1.0 if s is None else [float(x) for x in s] if isinstance(s, list) else float(s),
                "clip": t.get("clip"),
                "history": int(t.get("history_length") or 1),
            }
        )
    out = {
        "actuation": actuation or ("position" if fmt == "unitree_rl_mjlab" else "torque_pd"),
        "first_call": "immediate",
        "precision": "float32",
        "joints": joints,
        "observation": terms,
        "_step_dt": step_dt,
        "_command_ranges": _ranges(c, where),
    }
    return out
