"""A torque PD law as data: what a task asks the worlds to apply before every physics step.

The law belongs to the task (its gains, its joints, its actuators); the worlds run it
(:meth:`torchrl_abs.envs.worlds.ThreadWorlds.step_pd`, in C where they can), so a torque-PD robot
never comes back to Python between physics steps.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

__all__ = ["PDLaw"]


@dataclass(frozen=True, eq=False)
class PDLaw:
    """A torque PD law applied before every physics step of :meth:`ThreadWorlds.step_pd` /
    :meth:`BatchWorlds.step_pd`: for PD joint ``i`` of world ``w``::

        tau = (target[w, i] - qpos[qpos_adr[i]]) * kp[i] + (0.0 - qvel[qvel_adr[i]]) * kd[i]
        ctrl[actuator_ids[i]] = tau                           # effort None
        ctrl[actuator_ids[i]] = clip(tau, -effort[i], effort[i])  # else

    in float64, each operation rounded once (numpy's arithmetic, no fused multiply-add). The gains
    are taken as float64: float32 gains (legged_gym's yaml arrays) are kept exactly, so the law is
    numpy's ``(target - qpos) * kp + (zeros - qvel) * kd`` with the float32 values upcast. Actuators
    outside ``actuator_ids`` keep the ctrl they have.

    Args:
        kp, kd: (n,) gains.
        qpos_adr, qvel_adr: (n,) each joint's qpos and qvel address.
        actuator_ids: (n,) the actuator each joint's torque goes to (distinct).
        effort: (n,) positive torque bounds (``inf``: that joint unbounded), or ``None`` (no clip).
    """

    kp: np.ndarray
    kd: np.ndarray
    qpos_adr: np.ndarray
    qvel_adr: np.ndarray
    actuator_ids: np.ndarray
    effort: np.ndarray | None = None

    def __post_init__(self):
        kp = np.asarray(self.kp)
        if kp.ndim != 1 or len(kp) < 1:
            raise ValueError(f"kp must be a 1-D array of one gain per PD joint, got shape {kp.shape}")
        n = len(kp)
        for name in ("kp", "kd", "effort"):
            value = getattr(self, name)
            if value is None and name == "effort":
                continue
            a = np.asarray(value)
            if a.shape != (n,):
                raise ValueError(f"{name} must have shape ({n},) (one entry per PD joint, as kp), got {a.shape}")
            if not np.issubdtype(a.dtype, np.floating) and not np.issubdtype(a.dtype, np.integer):
                raise ValueError(f"{name} must be real numbers, got dtype {a.dtype}")
            a = np.array(a, dtype=np.float64)  # a copy: made read-only below, the C loop reads it
            if name == "effort" and not (a > 0).all():
                raise ValueError(f"effort must be > 0 (inf: no bound on that joint), got {a.tolist()}")
            if name != "effort" and not np.isfinite(a).all():
                raise ValueError(f"{name} must be finite, got {a.tolist()}")
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        for name in ("qpos_adr", "qvel_adr", "actuator_ids"):
            a = np.asarray(getattr(self, name))
            if a.shape != (n,):
                raise ValueError(f"{name} must have shape ({n},) (one entry per PD joint, as kp), got {a.shape}")
            if not np.issubdtype(a.dtype, np.integer) or (a < 0).any():
                raise ValueError(f"{name} must be non-negative integers, got {a.tolist()}")
            a = np.array(a, dtype=np.int32)
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        if len(np.unique(self.actuator_ids)) != n:
            raise ValueError(f"actuator_ids must be distinct, got {self.actuator_ids.tolist()}")

    @property
    def num_joints(self) -> int:
        return len(self.kp)

    def check_model(self, model: mujoco.MjModel) -> None:
        """ValueError unless every address is inside ``model`` (qpos, qvel, actuators)."""
        sizes = (("qpos_adr", model.nq, "nq"), ("qvel_adr", model.nv, "nv"), ("actuator_ids", model.nu, "nu"))
        for name, size, what in sizes:
            a = getattr(self, name)
            if (a >= size).any():
                raise ValueError(f"{name} must be < the model's {what} = {size}, got {a.tolist()}")

    def torque(self, target: np.ndarray, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        """The law in numpy: (..., n) torques from (..., n) float64 targets and (..., nq) / (..., nv)
        states (the reference of the C loop's, operation by operation)."""
        tau = (target - qpos[..., self.qpos_adr]) * self.kp + (0.0 - qvel[..., self.qvel_adr]) * self.kd
        return tau if self.effort is None else np.clip(tau, -self.effort, self.effort)
