"""The task that runs a deploy contract (:mod:`torchrl_abs.robots.contract`) on the batched worlds.

:class:`ContractTask` is a :class:`~torchrl_abs.robots.tasks.PDTask` whose constants come from a
contract instead of legged_gym's fixed layout: its joints are the contract's table (any MJCF joints,
any actuators, in the policy's order), its action becomes physics as the contract says (torque PD at
every physics step, inside the batched step; or the targets of MuJoCo's position actuators), and its
observation is the contract's list of terms with their scales, clips and histories. The fall rule,
the fitness (the distance the base walks) and the reset noise are the PD task's.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from torchrl_abs.robots.contract import (
    SHIPPED_CONTRACTS,
    Contract,
    actuator_ids,
    apply_to_spec,
    compile_contract_model,
    load_contract,
    shipped_contract,
)
from torchrl_abs.robots.legs import find_leg_links
from torchrl_abs.robots.pd import PDLaw
from torchrl_abs.robots.registry import Link, Robot, get_robot, register_robot
from torchrl_abs.robots.tasks import STANDING_FRACTION, PDTask

__all__ = ["ContractTask", "contract_task"]

_VEL = int(mujoco.mjtStage.mjSTAGE_VEL)


@dataclass
class ContractTask(PDTask):
    """A contract's policy run as its authors deploy it (module docstring).

    Args:
        contract: the :class:`~torchrl_abs.robots.contract.Contract`.
        start: where an episode starts: ``"mjcf"`` (the MJCF's pose, joints at their ``qpos0``: legged_gym's
            deploy), ``"default"`` (the MJCF's base pose, the table's joints at their default angles) or
            ``"keyframe"`` (the contract's keyframe); the root's height follows the body as for every robot.
    """

    contract: Contract | None = None
    start: str | None = None

    def __post_init__(self):
        c = self.contract
        if not isinstance(c, Contract):
            raise ValueError(f"contract must be a Contract (load_contract), got {type(c).__name__}")
        if self.start is None:
            self.start = c.start
        if self.start not in ("mjcf", "default", "keyframe"):
            raise ValueError(f"start must be one of ['mjcf', 'default', 'keyframe'], got {self.start!r}")
        if self.start == "keyframe" and c.keyframe is None:
            raise ValueError("start 'keyframe' needs the contract's keyframe")
        n = c.num_joints
        prec = np.float64 if c.precision == "float64" else np.float32
        self._f32 = c.precision == "float32"  # the deploy's arithmetic is float32
        self.decimation = c.decimation
        self.frame_skip = c.decimation
        self.max_tilt = c.max_tilt
        self.min_base_height = c.min_base_height
        if c.min_base_height is not None:
            self.healthy_z_range = (float(c.min_base_height), np.inf)
        # kp / kd given to the task override the contract's (the actuator family's gains, a user's retune)
        for name in ("kp", "kd"):
            given = tuple(getattr(self, name))
            if given and len(given) != n:
                raise ValueError(f"{name} must have one entry per joint of the contract ({n}), got {len(given)}")
            setattr(self, name, given or tuple(float(getattr(j, name) or 0.0) for j in c.joints))
        self.default_angles = tuple(j.default for j in c.joints)
        self._kp = np.asarray(self.kp, dtype=prec)
        self._kd = np.asarray(self.kd, dtype=prec)
        self._zero = np.zeros(n, dtype=prec)
        self._default = np.asarray(self.default_angles, dtype=prec)
        self._effort = (
            None if all(j.effort is None for j in c.joints) else np.array([j.effort or np.inf for j in c.joints])
        )
        self._scale = np.asarray([j.action_scale for j in c.joints], dtype=np.float32)
        self._offset = np.asarray(
            [j.default if j.action_offset is None else j.action_offset for j in c.joints], dtype=prec
        )
        targets = [j.target_clip for j in c.joints]
        self._target_clip = (
            None
            if all(x is None for x in targets)
            else (
                np.array([-np.inf if x is None else x[0] for x in targets], dtype=prec),
                np.array([np.inf if x is None else x[1] for x in targets], dtype=prec),
            )
        )
        clips = [j.action_clip for j in c.joints]
        self._clip = (
            None
            if all(x is None for x in clips)
            else (
                np.array([-np.inf if x is None else x[0] for x in clips], dtype=np.float32),
                np.array([np.inf if x is None else x[1] for x in clips], dtype=np.float32),
            )
        )
        cmd = np.asarray(c.command, dtype=prec)
        self._terms = []
        names = [j.name for j in c.joints]
        for t in c.observation:
            scale = np.asarray(t.scale, dtype=np.float32 if self._f32 else np.float64)
            value = None
            if t.term == "velocity_commands":  # a constant: computed once, in the deploy's dtype
                command = cmd if t.clip is None else np.clip(cmd, *np.asarray(t.clip, dtype=prec))
                value = command * np.asarray(t.scale, dtype=prec)
                scale = scale.dtype.type(1.0)
            keep = None
            if t.mask:
                keep = np.array([0.0 if name in t.mask else 1.0 for name in names])
            self._terms.append((t, c.term_size(t), scale, value, keep))
        self._needs = {t.source.split(":")[0] for t in c.observation if t.source}
        self.fields = tuple(f for f, s in (("sensordata", "sensor"), ("site_xmat", "site")) if s in self._needs)
        self.step_stage = _VEL if self.fields else int(mujoco.mjtStage.mjSTAGE_NONE)
        dt = c.physics_dt
        self.physics_dt = float(dt) if dt is not None else 0.0  # the MJCF's, read in check_model
        self._warmup = {"immediate": 0, "after_decimation": c.decimation, "mjcb_control": c.decimation - 1}[
            c.first_call
        ]
        self._phase = np.zeros((0, 2))
        self._hist: list[np.ndarray] | None = None
        self._law: PDLaw | None = None
        self._pushed_at: np.ndarray | None = None
        self.info_keys = ("x_velocity", "tilt")
        self.action_bounded = False

    @property
    def num_joints(self) -> int:
        return self.contract.num_joints

    # ------------------------------------------------------------------ the model
    def check_model(self, model):
        c = self.contract
        if model.njnt < 1 or model.jnt_type[0] != mujoco.mjtJoint.mjJNT_FREE:
            raise ValueError(f"contract {c.name}: the robot's first joint must be its free base joint")
        if model.nu != c.num_joints:
            raise ValueError(f"contract {c.name}: the model has {model.nu} actuators, the joint table {c.num_joints}")
        if c.physics_dt is not None and model.opt.timestep != c.physics_dt:
            raise ValueError(
                f"the model's timestep {model.opt.timestep} is not the contract's physics_dt {c.physics_dt}"
            )
        self.physics_dt = float(model.opt.timestep)
        ids = [model.joint(j.name).id for j in c.joints]
        self._qadr = np.array([model.jnt_qposadr[j] for j in ids], dtype=np.int64)
        self._vadr = np.array([model.jnt_dofadr[j] for j in ids], dtype=np.int64)
        self._act = np.array(actuator_ids(c, model), dtype=np.int64)
        self._sources = []
        for t, *_ in self._terms:
            src = t.source or ""
            if src.startswith("sensor:"):
                s = model.sensor(src[7:])
                self._sources.append(("sensor", int(s.adr[0])))
            elif src.startswith("site:"):
                self._sources.append(("site", int(model.site(src[5:]).id)))
            else:
                self._sources.append((src or None, None))
        if c.keyframe is not None:
            key = model.key(c.keyframe)
            self._key_qpos, self._key_ctrl = key.qpos.copy(), key.ctrl.copy()
        else:
            self._key_qpos, self._key_ctrl = None, np.zeros(model.nu)
        self._qpos0 = model.qpos0.copy()
        if self.min_base_height is None:
            stand = self._key_qpos[2] if self.start == "keyframe" else model.qpos0[2]
            self.min_base_height = round(STANDING_FRACTION * float(stand), 4)
            self.healthy_z_range = (self.min_base_height, np.inf)

    # ------------------------------------------------------------------ physics
    def pd_law(self) -> PDLaw:
        """The contract's torque PD law on its joints' addresses and actuators (set by :meth:`check_model`):
        ``tau = (target - q) * kp + (0 - dq) * kd``, clipped to ``effort`` where the contract gives one."""
        return PDLaw(self._kp, self._kd, self._qadr, self._vadr, self._act, self._effort)

    def _torque_pd(self, worlds, target: np.ndarray, active, nstep: int) -> None:
        # the worlds apply the law before every physics step (in C where they can): no return to Python
        if self._law is None:
            self._law = self.pd_law()
        if getattr(worlds, "pd", None) is not self._law:
            worlds.set_pd(self._law)
        worlds.step_pd(target, nstep, worlds=active, stage=self.step_stage)

    def _apply(self, worlds, target: np.ndarray, active, nstep: int) -> None:
        if nstep < 1:
            return
        if self.contract.actuation == "torque_pd":
            self._torque_pd(worlds, target, active, nstep)
        else:
            ctrl = np.zeros((worlds.num_worlds, len(self._act)))
            ctrl[:, self._act] = target
            worlds.step(ctrl, nstep, worlds=active, stage=self.step_stage)

    def advance(self, worlds, action, active):
        a = action.astype(np.float32)
        if self._clip is not None:
            a = np.clip(a, *self._clip)
        target = a * self._scale + self._offset
        if self._target_clip is not None:  # Isaac Lab clips the processed action
            target = np.clip(target, *self._target_clip)
        self._apply(worlds, target, active, self.decimation)

    def settle(self, worlds, reset):
        reset = np.asarray(reset)
        if self.contract.first_call == "immediate":
            return
        if self.contract.first_call == "after_decimation":
            target = np.broadcast_to(self._default, (worlds.num_worlds, self.num_joints))
            self._apply(worlds, target, reset, self._warmup)
        elif self._warmup > 0:  # the initial ctrl (the keyframe's) until the control callback's first call
            ctrl = np.broadcast_to(self._key_ctrl, (worlds.num_worlds, len(self._key_ctrl)))
            worlds.step(np.ascontiguousarray(ctrl), self._warmup, worlds=reset, stage=self.step_stage)

    # ------------------------------------------------------------------ observation
    def obs_dim(self, nq, nv, nbody):
        return self.contract.obs_size

    def _gait(self, steps: np.ndarray) -> np.ndarray:
        """(B, size) the gait clock's entries after ``steps`` policy steps."""
        g = self.contract.gait
        need = int(steps.max(initial=0))
        if len(self._phase) <= need:
            rows = []
            if g.style == "legged_gym":
                for k in range(max(2 * need, 1024) + 1):
                    count = (self._warmup + k * self.decimation) * self.physics_dt
                    phase = count % g.period / g.period
                    rows.append((np.sin(2 * np.pi * phase), np.cos(2 * np.pi * phase)))
            else:
                phase = np.asarray(g.offsets, dtype=np.float64)
                dphi = 2 * np.pi * g.frequency * (self.physics_dt * self.decimation)
                for _ in range(max(2 * need, 1024) + 1):
                    ph = phase
                    if g.stand_below is not None and np.linalg.norm(self.contract.command) < g.stand_below:
                        ph = np.ones(len(phase)) * np.pi
                    rows.append(np.concatenate([np.cos(ph), np.sin(ph)]))
                    phase = np.fmod(phase + dphi + np.pi, 2 * np.pi) - np.pi
            self._phase = np.asarray(rows, dtype=np.float64)
        return self._phase[steps]

    def _value(self, k: int, s) -> np.ndarray:
        t, size, scale, value, keep = self._terms[k]
        kind, where = self._sources[k]
        qpos, qvel = s["qpos"], s["qvel"]
        n = len(qpos)
        if value is not None:
            return np.broadcast_to(value, (n, size))
        if t.term == "base_ang_vel":
            v = s["sensordata"][:, where : where + 3] if kind == "sensor" else qvel[:, 3:6]
        elif t.term == "base_lin_vel":
            if kind == "sensor":
                v = s["sensordata"][:, where : where + 3]
            else:  # the free joint's world velocity in the base frame
                rot = self.rotations(qpos[:, 3:7])
                v = np.einsum("bji,bj->bi", rot, qvel[:, :3])
        elif t.term == "projected_gravity":
            if kind == "site":
                v = -s["site_xmat"].reshape(n, -1, 9)[:, where, 6:9]  # xmat.T @ (0, 0, -1)
            else:
                v = self.gravity(qpos[:, 3:7])
        elif t.term == "joint_pos_rel":
            q = qpos[:, self._qadr]
            v = (q.astype(np.float32) if self._f32 else q) - self._default
        elif t.term == "joint_pos":
            q = qpos[:, self._qadr]
            v = q.astype(np.float32) if self._f32 else q
        elif t.term == "joint_vel_rel":
            v = qvel[:, self._vadr]
        elif t.term == "last_action":
            v = s["last_action"]
        else:  # gait_phase
            v = self._gait(s["step_count"])
        if self._f32:  # a C++ deploy reads the state into floats
            v = np.asarray(v, dtype=np.float32)
        if keep is not None:
            v = v * keep.astype(v.dtype)
        if t.clip is not None:
            v = np.clip(v, *np.asarray(t.clip, dtype=v.dtype))
        return v * scale

    @staticmethod
    def rotations(quat: np.ndarray) -> np.ndarray:
        """(B, 3, 3) rotation matrices (base to world) of (B, 4) unit quaternions (w, x, y, z), as
        ``mju_quat2Mat``."""
        w, x, y, z = (quat[:, i] for i in range(4))
        r = np.empty((len(quat), 3, 3))
        r[:, 0, 0] = 1 - 2 * (y * y + z * z)
        r[:, 0, 1] = 2 * (x * y - w * z)
        r[:, 0, 2] = 2 * (x * z + w * y)
        r[:, 1, 0] = 2 * (x * y + w * z)
        r[:, 1, 1] = 1 - 2 * (x * x + z * z)
        r[:, 1, 2] = 2 * (y * z - w * x)
        r[:, 2, 0] = 2 * (x * z - w * y)
        r[:, 2, 1] = 2 * (y * z + w * x)
        r[:, 2, 2] = 1 - 2 * (x * x + y * y)
        return r

    def observation(self, s):
        steps = s["step_count"]
        n = len(steps)
        current = [self._value(k, s).astype(np.float32) for k in range(len(self._terms))]
        if self._hist is None or len(self._hist[0]) != n:
            self._hist = [np.zeros((n, t.history, size), dtype=np.float32) for t, size, *_ in self._terms]
            self._pushed_at = np.full(n, -1, dtype=np.int64)
        fresh = steps == 0
        moved = (steps != self._pushed_at) & ~fresh
        for h, v in zip(self._hist, current, strict=True):
            if fresh.any():  # a new episode: the whole history is its first observation (Isaac Lab's buffer)
                h[fresh] = v[fresh, None, :]
            if moved.any():
                h[moved, :-1] = h[moved, 1:]
                h[moved, -1] = v[moved]
        self._pushed_at = steps.copy()
        return np.concatenate([h.reshape(n, -1) for h in self._hist], axis=1)

    # ------------------------------------------------------------------ reset
    def reset_state(self, rng, init_qpos, model):
        n, sc = len(init_qpos), self.reset_noise_scale
        qpos = init_qpos.copy()
        if self.start == "keyframe":
            shift = init_qpos[:, 2] - self._qpos0[2]  # the root's height follows the body
            qpos[:] = self._key_qpos
            qpos[:, 2] += shift
        elif self.start == "default":
            qpos[:, self._qadr] = self._default
        qpos[:, 7:] += rng.uniform(-sc, sc, size=(n, model.nq - 7))
        return qpos, rng.uniform(-sc, sc, size=(n, model.nv))


def contract_task(contract: Contract, **overrides) -> ContractTask:
    """The contract's task with keyword overrides of its constants (``reset_noise_scale=0``, ``start=``)."""
    start = overrides.pop("start", None)
    if contract.physics_dt is None:
        raise ValueError(f"contract {contract.name}: not checked against its MJCF (load it with check=True)")
    return ContractTask(contract=contract, start=start, **overrides)


# ---------------------------------------------------------------------------------------------- robots
#: where each shipped contract's files come from (the folder it is read against)
CONTRACT_SOURCES = {
    "unitree-rl-lab-g1": "unitreerobotics/unitree_rl_lab (policy, deploy.yaml) with unitreerobotics/unitree_mujoco's "
    "G1 MJCF",
    "unitree-rl-mjlab-g1": "unitreerobotics/unitree_rl_mjlab (policy, deploy.yaml) with mjlab's G1 scene",
    "playground-g1": "google-deepmind/mujoco_playground (sim2sim ONNX policy) with MuJoCo Menagerie's G1",
    "playground-go1": "google-deepmind/mujoco_playground (sim2sim ONNX policy) with MuJoCo Menagerie's Go1",
    "playground-t1": "google-deepmind/mujoco_playground (sim2sim ONNX policy) with MuJoCo Menagerie's Booster T1",
    "playground-berkeley-humanoid": "google-deepmind/mujoco_playground (sim2sim ONNX policy) with its Berkeley "
    "Humanoid",
}


def contract_robot(contract: Contract, *, name: str | None = None):
    """A :class:`~torchrl_abs.robots.Robot` that runs ``contract``: its MJCF (with the contract's physics
    dt and armature), :class:`ContractTask`, and the links the body-shape attack rescales (the
    contract's ``links``, else the legs found from the kinematic tree)."""

    def task(**overrides):
        return contract_task(contract, **overrides)

    task.__qualname__ = "ContractTask"
    if contract.links:
        links = tuple(Link(body, display) for body, display in contract.links.items())
    else:
        links = find_leg_links(compile_contract_model(contract))
    return Robot(
        name=name or contract.name,
        xml_path=contract.mjcf,
        task=task,
        links=links,
        arena_bytes=1 << 20,
        missing_meshes=contract.missing_meshes,
        get_it=CONTRACT_SOURCES.get(contract.name, f"the files its contract {contract.source} names"),
        edit_spec=lambda spec: apply_to_spec(contract, spec),
        contract=contract,
    )


def register_contract(
    source,
    *,
    name: str | None = None,
    root: str | None = None,
    missing_meshes: str | None = None,
    overwrite: bool = True,
):
    """Register the robot of a contract (a :class:`Contract`, a contract file, or a shipped contract's
    name read against the folder ``root``) under ``name`` (default: the contract's); registering the
    same contract again returns the registered robot."""
    if isinstance(source, Contract):
        contract = source
    elif isinstance(source, str) and source in SHIPPED_CONTRACTS:
        if root is None:
            raise ValueError(f"contract {source!r} is read against the folder of its files: give root (--asset-root)")
        contract = load_contract(shipped_contract(source), root=root, missing_meshes=missing_meshes)
    else:
        contract = load_contract(source, root=root, missing_meshes=missing_meshes)
    robot = contract_robot(contract, name=name)
    try:
        if get_robot(robot.name).contract == contract:
            return get_robot(robot.name)
    except ValueError:
        pass
    return register_robot(robot, overwrite=overwrite)


def register_shipped(asset_root, *, name: str, missing_meshes: str = "error"):
    """Register the shipped contract ``name`` read against the folder ``asset_root`` (the
    :data:`~torchrl_abs.robots.registry.PROVIDED_ROBOTS` hook of ``--robot NAME --asset-root DIR``)."""
    return register_contract(name, root=asset_root, missing_meshes=missing_meshes)
