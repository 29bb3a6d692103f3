"""MorphologyTransform: give a running MuJoCo-backed TorchRL env a new body at reset.

    >>> import torch
    >>> from tensordict import TensorDict
    >>> from torchrl.envs import GymEnv, TransformedEnv
    >>> from torchrl_abs.envs import MorphologyTransform
    >>> env = TransformedEnv(GymEnv("Walker2d-v5"), MorphologyTransform("walker2d", attack="length", eps=0.05))
    >>> td = env.reset(TensorDict({("morph", "delta"): torch.full((7,), 0.05)}))  # every part 5% longer
    >>> td["morph", "delta"]
    tensor([0.0500, 0.0500, 0.0500, 0.0500, 0.0500, 0.0500, 0.0500], dtype=torch.float64)

The transform declares ``("morph", "delta")`` in the state spec. When a reset brings a
delta that differs from the current body, it compiles the new body from the unmodified MJCF
(:class:`~torchrl_abs.morphology.BodyShapeSpace`) and copies the compiled model's arrays
into the env's own ``MjModel`` in place, *before* the base env resets, so that the reset
pose, the renderer and every reference the env holds see the new body. Nothing is written
to disk. Without a delta the body is left as it is.

Supported base envs: TorchRL's ``GymEnv`` of a Gymnasium MuJoCo env (``Walker2d-v5``,
``Ant-v5``, ``Humanoid-v5``; Gymnasium's ``init_qpos`` follows the body) and
``DMControlEnv`` (dm_control physics). Inside ``SerialEnv``/``ParallelEnv`` put one transform
in each worker (one body per worker); the stacked delta of shape ``[num_workers, D]`` is
split over the workers by TorchRL.
"""

from __future__ import annotations

import mujoco
import numpy as np
import torch
from gymnasium.utils import seeding
from tensordict import TensorDictBase
from torchrl.data import Bounded, Composite, Unbounded
from torchrl.envs import Transform

from torchrl_abs.keys import DELTA_KEY, LATENCY_KEY, SEED_KEY
from torchrl_abs.morphology.physics import perturbation_space

__all__ = ["ActionDelay", "MorphologyTransform", "copy_model_into"]

_STAT_FIELDS = ("meaninertia", "meanmass", "meansize", "extent", "center")


def copy_model_into(dst: mujoco.MjModel, src: mujoco.MjModel) -> None:
    """Copy every array and the statistics of ``src`` into ``dst`` in place.

    Both must have the same sizes (models compiled from one MJCF with other dimensions).
    """
    pairs = []
    for name in dir(src):  # check the whole layout first: a change is applied whole or not at all
        if name.startswith("_"):
            continue
        value = getattr(src, name)
        if not isinstance(value, np.ndarray):
            continue
        target = getattr(dst, name, None)
        if not isinstance(target, np.ndarray) or target.shape != value.shape:
            shape = None if target is None else getattr(target, "shape", None)
            raise ValueError(
                f"wrong robot: the env's MuJoCo model does not have the layout of this robot's model (field {name} "
                f"has shape {value.shape} in the robot's model, {shape} in the env's); nothing was changed"
            )
        pairs.append((target, value))
    for target, value in pairs:
        if target.size:
            np.copyto(target, value)
    for name in _STAT_FIELDS:
        setattr(dst.stat, name, getattr(src.stat, name))


def _find_mujoco(env):
    """The ``(MjModel, after_copy)`` of a TorchRL env wrapping MuJoCo."""
    inner = getattr(env, "_env", None)
    unwrapped = getattr(inner, "unwrapped", None)
    if unwrapped is not None and isinstance(getattr(unwrapped, "model", None), mujoco.MjModel):

        def after_gymnasium(model: mujoco.MjModel) -> None:
            unwrapped.init_qpos = model.qpos0.copy()

        return unwrapped.model, after_gymnasium
    physics = getattr(inner, "physics", None)
    if physics is not None and hasattr(physics, "model") and hasattr(physics.model, "ptr"):
        return physics.model.ptr, lambda model: None
    raise ValueError(
        f"MorphologyTransform needs a GymEnv of a Gymnasium MuJoCo env or a DMControlEnv, got {type(env).__name__}"
    )


#: reset key of an episode's seed: a Gymnasium base env draws its reset noise as ``reset(seed=...)``


def _seed_reset_noise(base_env, seed: int) -> None:
    """Seed a Gymnasium env's reset noise exactly as ``env.reset(seed=seed)`` does."""
    unwrapped = getattr(getattr(base_env, "_env", None), "unwrapped", None)
    if unwrapped is None or not hasattr(unwrapped, "np_random"):
        raise ValueError(f"episode_seed: {type(base_env).__name__} is not a Gymnasium env, whose reset noise it seeds")

    unwrapped._np_random, unwrapped._np_random_seed = seeding.np_random(int(seed))


class MorphologyTransform(Transform):
    """Rebuild the base env's MuJoCo model whenever a reset brings a body-shape delta.

    Args:
        robot: registered robot whose MJCF the base env runs (``"walker2d"``, ``"ant"``,
            ``"humanoid"``, ``"dmc-walker"``).
        attack: ``"length"``, ``"thickness"`` or ``"both"``.
        eps: bound of ``|delta|``.
        keep_clearance: see :class:`~torchrl_abs.morphology.BodyShapeSpace`.

    A reset may also bring ``"episode_seed"`` (>= 0): a Gymnasium base env then draws that
    episode's reset noise as ``env.reset(seed=episode_seed)`` does.
    """

    def __init__(self, robot: str, *, attack: str = "length", eps: float = 0.1, keep_clearance: bool = True):
        super().__init__(in_keys=[], out_keys=[], in_keys_inv=[], out_keys_inv=[])
        self.space = perturbation_space(robot, attack, eps, keep_clearance=keep_clearance)
        self.register_buffer("delta", torch.zeros(self.space.dim, dtype=torch.float64))
        self.rebuilds = 0  # number of bodies compiled, for users and tests
        self.max_latency = getattr(self.space, "max_latency", 0)  # a latency family: see _write_latency
        self._checked = False  # the base env runs this robot's model (checked at the first reset)

    def _check_robot(self) -> None:
        """ValueError naming both if the base env's MuJoCo model is not the robot's (its bodies,
        joints and actuators): a Walker2d transform on a Hopper env would edit the wrong body."""
        model, _ = _find_mujoco(self.parent.base_env)
        nominal = self.space.apply(np.zeros(self.space.dim))

        def layout(m):
            return [m.body(i).name for i in range(m.nbody)], m.njnt, m.nu

        if layout(model) != layout(nominal):
            name = self.space.robot.name
            (env_bodies, env_joints, env_nu), (bodies, joints, nu) = layout(model), layout(nominal)
            raise ValueError(
                f"MorphologyTransform({name!r}) is attached to the wrong robot: the env's MuJoCo model has bodies "
                f"{env_bodies} ({env_joints} joints, {env_nu} actuators), {name} has {bodies} ({joints} joints, "
                f"{nu} actuators)"
            )
        self._checked = True

    # --------------------------------------------------------------- spec hooks
    def _delta_spec(self, batch_size: torch.Size, device) -> Bounded:
        eps = self.space.eps
        return Bounded(-eps, eps, shape=(*batch_size, self.space.dim), dtype=torch.float64, device=device)

    def transform_input_spec(self, input_spec: Composite) -> Composite:
        state = input_spec["full_state_spec"]
        state["morph"] = Composite(
            delta=self._delta_spec(state.shape, state.device), shape=state.shape, device=state.device
        )
        state[SEED_KEY] = Unbounded(shape=state.shape, dtype=torch.int64, device=state.device)
        return input_spec

    # --------------------------------------------------------------- behaviour
    def _check_delay(self) -> None:
        """A latency family needs an :class:`ActionDelay` of at least its longest delay in the env."""
        transform = getattr(self.container, "transform", None)  # the TransformedEnv's (a Compose, or this one)
        found = [t for t in getattr(transform, "transforms", [transform]) if isinstance(t, ActionDelay)]
        if not found or found[0].max_latency < self.max_latency:
            raise ValueError(
                f"MorphologyTransform: attack {self.space.attack!r} delays actions up to {self.max_latency} control "
                f"steps: compose it with ActionDelay({self.max_latency}) in the same TransformedEnv"
            )

    def _reset_env_preprocess(self, tensordict: TensorDictBase | None) -> TensorDictBase | None:
        if not self._checked:
            self._check_robot()
            if self.max_latency:
                self._check_delay()
        if tensordict is not None and SEED_KEY in tensordict.keys():
            seed = int(tensordict.get(SEED_KEY).reshape(-1)[0])
            if seed >= 0:
                _seed_reset_noise(self.parent.base_env, seed)
        if tensordict is None or DELTA_KEY not in tensordict.keys(include_nested=True):
            return tensordict
        delta = tensordict.get(DELTA_KEY).detach().cpu().to(torch.float64).reshape(-1)
        if self.max_latency:  # the delay of this delta, for the ActionDelay's reset
            k = self.space.latency_steps(delta.numpy())  # validates: ValueError naming delta
            tensordict.set(LATENCY_KEY, torch.tensor(k, dtype=torch.int64).expand(tensordict.batch_size).clone())
        if torch.equal(delta, self.delta):
            return tensordict
        built = self.space.build(delta.numpy())  # validates: ValueError naming delta
        model, after_copy = _find_mujoco(self.parent.base_env)
        copy_model_into(model, built.model)
        after_copy(model)
        self.delta.copy_(delta)
        self.rebuilds += 1
        return tensordict

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        tensordict_reset.set(DELTA_KEY, self.delta.clone().reshape(*tensordict_reset.batch_size, -1))
        tensordict_reset.set(SEED_KEY, torch.full(tensordict_reset.batch_size, -1, dtype=torch.int64))
        return tensordict_reset

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        return next_tensordict


class ActionDelay(Transform):
    """Apply each action ``k`` control steps late: the latency of a real robot's control loop.

    Args:
        max_latency: the longest delay a reset may ask for, in control steps (>= 1).
        action_key: the action's key.

    A reset may bring ``("morph", "latency")`` (an int in ``[0, max_latency]``, one per env of
    the batch), or a :class:`MorphologyTransform` of an attack with a latency family in the same
    env writes it from the reset's delta; without it the env keeps its delay (0 at first). The action sent at step ``t``
    reaches the base env at step ``t + k``; until the first one arrives the base env receives a
    zero action. What the policy sent stays in the rollout (TorchRL's inverse transforms act on
    a copy). The batched env's ``max_latency`` does the same in C-side worlds
    (:class:`~torchrl_abs.envs.MultiBodyEnv`).

        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl.envs import GymEnv, TransformedEnv
        >>> from torchrl_abs.envs import ActionDelay
        >>> env = TransformedEnv(GymEnv("Walker2d-v5"), ActionDelay(3))
        >>> td = env.reset(TensorDict({("morph", "latency"): torch.tensor(2)}))
        >>> td["morph", "latency"]
        tensor(2)
    """

    def __init__(self, max_latency: int, *, action_key="action"):
        if isinstance(max_latency, bool) or not isinstance(max_latency, int) or max_latency < 1:
            raise ValueError(f"max_latency must be an int >= 1 (control steps), got {max_latency!r}")
        super().__init__(in_keys=[], out_keys=[], in_keys_inv=[action_key], out_keys_inv=[action_key])
        self.max_latency = int(max_latency)
        self.action_key = action_key
        self.latency: torch.Tensor | None = None  # (*batch,) int64, made at the first reset
        self._sent: torch.Tensor | None = None  # (*batch, max_latency, *action): sent j + 1 steps ago

    def transform_input_spec(self, input_spec: Composite) -> Composite:
        state = input_spec["full_state_spec"]
        spec = Bounded(0, self.max_latency, shape=state.shape, dtype=torch.int64, device=state.device)
        if "morph" not in state.keys():
            state["morph"] = Composite(shape=state.shape, device=state.device)
        state[LATENCY_KEY] = spec
        return input_spec

    def _reset_env_preprocess(self, tensordict: TensorDictBase | None) -> TensorDictBase | None:
        batch = self.parent.batch_size
        if self.latency is None:
            action = self.parent.full_action_spec[self.action_key]
            self.latency = torch.zeros(batch, dtype=torch.int64)
            self._sent = torch.zeros((*batch, self.max_latency, *action.shape[len(batch) :]), dtype=action.dtype)
        if tensordict is not None and LATENCY_KEY in tensordict.keys(include_nested=True):
            self._check_latency(tensordict.get(LATENCY_KEY))  # before the base env resets
        return tensordict

    def _check_latency(self, k: torch.Tensor) -> None:
        if k.is_floating_point() or k.dtype == torch.bool or (k < 0).any() or (k > self.max_latency).any():
            raise ValueError(
                f"latency must be ints in [0, max_latency = {self.max_latency}] control steps, got {k.tolist()}"
            )

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        # here, not before the reset: a MorphologyTransform anywhere in the Compose has written the
        # delay of its delta by now (TorchRL runs the pre-reset hooks last transform first)
        batch = self.parent.batch_size
        mask = torch.ones(batch, dtype=torch.bool)
        if "_reset" in tensordict.keys():
            mask = tensordict.get("_reset").reshape(batch)
        if LATENCY_KEY in tensordict.keys(include_nested=True):
            k = tensordict.get(LATENCY_KEY).reshape(batch)
            self._check_latency(k)
            self.latency = torch.where(mask, k.to(torch.int64), self.latency)
        self._sent[mask] = 0
        tensordict_reset.set(LATENCY_KEY, self.latency.clone().reshape(tensordict_reset.batch_size))
        return tensordict_reset

    def _inv_call(self, tensordict: TensorDictBase) -> TensorDictBase:
        sent = tensordict.get(self.action_key)
        if self.latency is None:
            raise RuntimeError("ActionDelay: reset the env before stepping it")
        n = self.latency.ndim
        k = self.latency.reshape(*self.latency.shape, *([1] * (sent.ndim - n)))
        index = (k - 1).clamp(min=0).unsqueeze(n).expand(*self._sent.shape[:n], 1, *sent.shape[n:])
        queued = self._sent.to(sent.dtype).gather(n, index).squeeze(n)
        applied = torch.where(k == 0, sent, queued)
        newest = sent.detach().unsqueeze(n).to(self._sent.dtype)
        self._sent = torch.cat([newest, self._sent.narrow(n, 0, self.max_latency - 1)], dim=n)
        tensordict.set(self.action_key, applied)
        return tensordict

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        return next_tensordict
