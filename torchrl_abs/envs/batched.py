"""A TorchRL env of B worlds, each of which may carry its own body.

    >>> import torch
    >>> from torchrl_abs.envs import MultiBodyEnv
    >>> env = MultiBodyEnv("walker2d", num_worlds=4, attack="length", eps=0.05, seed=0)
    >>> td = env.reset(env.reset_with_delta(torch.zeros(4, 7)))  # every world clean
    >>> td = env.rand_step(td)
    >>> td["next", "reward"].shape
    torch.Size([4, 1])

Per-world perturbations arrive at reset through the TensorDict as ``("morph", "delta")``
of shape ``[B, D]`` (declared in the state spec); each world reset with a delta is rebuilt
from the unmodified MJCF (:class:`~torchrl_abs.morphology.BodyShapeSpace`), keeps that body
until a later reset brings another, and worlds reset without one keep theirs. Partial
resets (``"_reset"`` of shape ``[B, 1]``) work as TorchRL's collectors expect.

Dynamics, observations, rewards, terminations and truncation are Gymnasium v5's (see
:mod:`torchrl_abs.robots.tasks`). A world whose simulation becomes unstable ends its episode as a fall
(``terminated``) with ``("info", "unstable")`` set.
"""

from __future__ import annotations

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from torchrl_abs.envs.worlds import make_worlds
from torchrl_abs.keys import DELTA_KEY, LATENCY_KEY
from torchrl_abs.morphology.physics import perturbation_space
from torchrl_abs.robots import check_initial_health, get_task
from torchrl_abs.robots.tasks import Task

__all__ = ["MultiBodyEnv"]

_BODY_CACHE_SIZE = 256  # compiled bodies kept (an attack generation has 2 NP <= 76 distinct bodies)
#: and at most this many bytes of them: a mesh robot's model is large (the H1's: 57 MB, its meshes),
#: where a capsule walker's is 0.1-0.5 MB
BODY_CACHE_BYTES = 1 << 30


#: the largest |action| taken as a control: beyond it a step is unstable (the episode falls)
MAX_ABS_ACTION = 1e6


class MultiBodyEnv(EnvBase):
    """B MuJoCo worlds of one robot, each with its own body, stepped together in C.

    Args:
        robot: ``"walker2d"``, ``"ant"``, ``"humanoid"`` (Gymnasium v5 tasks) or
            ``"dmc-walker"`` (dm_control walker-walk).
        num_worlds: B, the batch size.
        attack: which part attribute ``delta`` scales (``"length"``, ``"thickness"``, ``"both"``).
        eps: bound of ``|delta|`` accepted at reset.
        follow_body_height: move the healthy-height window with the root shift of each body
            (default False: Gymnasium's fixed window, see the README).
        freeze_done: do not simulate a world whose episode is done until it is reset (its
            observation stays, its reward is 0, it stays done). For evaluation loops that
            leave finished worlds idle; collectors reset done worlds anyway. Default False:
            a done world keeps stepping, as a Gymnasium env does.
        num_threads: physics threads (default: all CPUs).
        backend: ``"auto"``, ``"batch"`` (``mujoco.batch``) or ``"threads"``; see :mod:`.worlds`.
        dtype: dtype of observations and rewards (physics is float64 throughout).
        max_latency: the longest action delay a world may get, in control steps (default 0: none).
            A reset may then bring ``("morph", "latency")`` (``[B]`` ints in ``[0, max_latency]``;
            worlds reset without one keep theirs): world ``i``'s action of step ``t`` reaches its
            actuators at step ``t + k_i``, and until then they hold a zero command (a torque motor
            at rest, a PD servo at its default target). The policy's observed last action (PD
            tasks) is the one it sent; the control cost is the applied one's, as a Gymnasium env
            wrapped so that it receives each action late. An attack with a latency family
            (``attack="length,latency=3"``) sets each world's delay from its delta instead (a
            ``("morph", "latency")`` in the reset is then ignored: TorchRL's loops carry the one
            the env reported back into the next reset).
        render_assets: keep the MJCF's textures in the worlds' models (default False: every world's
            body is compiled without them, the same physics in less memory; :func:`torchrl_abs.viz.record_episode`
            turns them on to draw the worlds).
        body_obs_scale: if given, the observation ends with each world's ``delta / body_obs_scale``
            (policies that observe their body, ``ppo_train --observe-body``: the scale is the
            policy's training eps, whatever this env's ``eps``).
        seed: seed of the reset noise.
        device: TorchRL device of the outputs.
        **task_kwargs: overrides of the task's constants (e.g. ``max_episode_steps=200``).
    """

    def __init__(
        self,
        robot: str = "walker2d",
        num_worlds: int = 1,
        *,
        attack: str = "length",
        eps: float = 0.1,
        follow_body_height: bool = False,
        freeze_done: bool = False,
        num_threads: int | None = None,
        backend: str = "auto",
        dtype: torch.dtype = torch.float32,
        max_latency: int = 0,
        render_assets: bool = False,
        body_obs_scale: float | None = None,
        seed: int | None = None,
        device: str | torch.device = "cpu",
        **task_kwargs,
    ):
        if isinstance(num_worlds, bool) or not isinstance(num_worlds, int) or num_worlds < 1:
            raise ValueError(f"num_worlds must be an int >= 1, got {num_worlds!r}")
        self.task: Task = get_task(robot, **task_kwargs)
        super().__init__(device=device, batch_size=torch.Size([num_worlds]))
        self.robot = robot
        self.space = perturbation_space(robot, attack, eps, render_assets=render_assets)
        self.follow_body_height = bool(follow_body_height)
        self.freeze_done = bool(freeze_done)
        self._dtype = dtype
        nominal = self.space.build(np.zeros(self.space.dim))
        self._nominal_model = nominal.model
        self.task.check_model(nominal.model)
        # before the first episode: a robot unhealthy at reset would end every episode at its first step
        check_initial_health(self.task, nominal.model, f"robot {getattr(robot, 'name', robot)!r}")
        self.worlds = make_worlds(
            nominal.model,
            num_worlds,
            self.task.fields,
            post_constraint=self.task.needs_cfrc_ext,
            num_threads=num_threads,
            backend=backend,
            native_pd=self.task.prefers_native_pd,
        )
        m = nominal.model
        self.nq, self.nv, self.nu = m.nq, m.nv, m.nu
        if body_obs_scale is not None and not 0 < float(body_obs_scale) < 1:
            raise ValueError(f"body_obs_scale must be in (0, 1) (a training eps), got {body_obs_scale!r}")
        self.body_obs_scale = None if body_obs_scale is None else float(body_obs_scale)
        self.obs_dim = self.task.obs_dim(m.nq, m.nv, m.nbody) + (self.space.dim if self.body_obs_scale else 0)
        self._delta = np.zeros((num_worlds, self.space.dim))
        self._z_range = np.tile(np.asarray(nominal.healthy_z_range(self.task.healthy_z_range), float), (num_worlds, 1))
        self._init_qpos = np.tile(m.qpos0, (num_worlds, 1))
        self._body_mass = np.tile(m.body_mass, (num_worlds, 1))
        self._steps = np.zeros(num_worlds, dtype=np.int64)
        self._last_action = np.zeros((num_worlds, m.nu), dtype=np.float32)  # observed by PD tasks
        if isinstance(max_latency, bool) or not isinstance(max_latency, int | np.integer) or max_latency < 0:
            raise ValueError(f"max_latency must be an int >= 0 (control steps), got {max_latency!r}")
        #: the attack's latency family (``"length,latency=3"``) sets each world's delay from its delta
        self._latency_from_delta = getattr(self.space, "max_latency", 0) > 0
        self.max_latency = max(int(max_latency), getattr(self.space, "max_latency", 0))
        self._latency = np.zeros(num_worlds, dtype=np.int64)
        # the actions sent and not yet applied: _sent[:, j] is the one sent j + 1 steps ago
        self._sent = np.zeros((num_worlds, self.max_latency, m.nu))
        self._done = np.zeros(num_worlds, dtype=bool)
        self._term_prev = np.zeros(num_worlds, dtype=bool)
        self._trunc_prev = np.zeros(num_worlds, dtype=bool)
        self._last_obs: np.ndarray | None = None
        # not "_cache": TorchRL's EnvBase keeps its cached values there (and clears it when specs change)
        self._bodies: dict[bytes, tuple] = {}
        self._rng = np.random.default_rng(seed)
        self._make_specs(m)

    # ------------------------------------------------------------------ specs
    def _make_specs(self, m) -> None:
        B = self.batch_size
        ctrl = m.actuator_ctrlrange
        if self.task.action_bounded:
            self.action_spec = Bounded(
                low=torch.as_tensor(ctrl[:, 0], dtype=self._dtype).expand(*B, m.nu),
                high=torch.as_tensor(ctrl[:, 1], dtype=self._dtype).expand(*B, m.nu),
                shape=(*B, m.nu),
                dtype=self._dtype,
                device=self.device,
            )
        else:  # e.g. PD targets: any real number
            self.action_spec = Unbounded(shape=(*B, m.nu), dtype=self._dtype, device=self.device)
        info = {k: Unbounded(shape=(*B,), dtype=torch.float64, device=self.device) for k in self.task.info_keys}
        info["unstable"] = Unbounded(shape=(*B,), dtype=torch.bool, device=self.device)
        self.observation_spec = Composite(
            observation=Unbounded(shape=(*B, self.obs_dim), dtype=self._dtype, device=self.device),
            info=Composite(info, shape=B, device=self.device),
            shape=B,
            device=self.device,
        )
        self.reward_spec = Unbounded(shape=(*B, 1), dtype=self._dtype, device=self.device)
        flag = Categorical(2, shape=(*B, 1), dtype=torch.bool, device=self.device)
        self.done_spec = Composite(
            done=flag, terminated=flag.clone(), truncated=flag.clone(), shape=B, device=self.device
        )
        eps = self.space.eps
        morph = {"delta": Bounded(-eps, eps, shape=(*B, self.space.dim), dtype=torch.float64, device=self.device)}
        if self.max_latency:
            morph["latency"] = Bounded(0, self.max_latency, shape=B, dtype=torch.int64, device=self.device)
        self.state_spec = Composite(
            morph=Composite(morph, shape=B, device=self.device),
            episode_seed=Unbounded(shape=B, dtype=torch.int64, device=self.device),
            shape=B,
            device=self.device,
        )

    # ------------------------------------------------------------------ helpers
    def reset_with_delta(self, delta: torch.Tensor) -> TensorDict:
        """A reset TensorDict that gives world ``i`` the body ``delta[i]`` ((B, D)); ValueError naming
        the shape expected (with the parts) for any other."""
        delta = torch.as_tensor(delta, dtype=torch.float64, device=self.device)
        self._check_width(delta)
        return TensorDict({DELTA_KEY: delta}, batch_size=self.batch_size, device=self.device)

    def _check_width(self, delta):
        """``delta`` if it holds one row of the space's width per world; ValueError naming both shapes."""
        B, D = self.batch_size[0], self.space.dim
        if tuple(delta.shape) not in ((B, D), (B, 1, D)):
            raise ValueError(
                f"delta must have shape ({B}, {D}): one row per world ({B} worlds) of the {self.space.attack} space "
                f"of {self.robot} ({D} parameters: {', '.join(self.space.names)}), got shape {tuple(delta.shape)}"
            )
        return delta

    def set_idle(self, worlds) -> None:
        """Mark worlds as done so that, with ``freeze_done``, they are not simulated until reset (they
        report ``truncated`` until then: a frozen world keeps the flags it had, and these are its)."""
        worlds = np.asarray(worlds)
        self._done[worlds] = True
        self._trunc_prev[worlds] = True

    def release(self, worlds) -> None:
        """Idle worlds give their bodies back: each carries the nominal model until its next reset, so
        that a finished body's compiled model (145 MB for the Unitree H1-2) is not kept alive by a
        world that no longer runs it. Their state is untouched; they are marked idle."""
        worlds = np.asarray(worlds, dtype=np.int64).reshape(-1)
        if len(worlds):
            self.set_idle(worlds)
            self._set_bodies(worlds, np.zeros((len(worlds), self.space.dim)))

    def healthy(self) -> np.ndarray:
        """(B,) bool: whether each world's current state is inside the task's healthy windows."""
        return np.asarray(self.task.healthy(self.worlds.state, self._z_range), dtype=bool)

    @property
    def running(self) -> np.ndarray:
        """(B,) bool: the worlds whose episode is running (not done, not idle)."""
        return ~self._done

    @property
    def delta(self) -> np.ndarray:
        """(B, D) the perturbation each world currently carries."""
        return self._delta.copy()

    def _body(self, delta: np.ndarray):
        """The compiled body of ``delta`` and its healthy window, from a small LRU cache (the M
        episodes of one candidate share one compiled model; at most ``_BODY_CACHE_SIZE`` models and
        ``BODY_CACHE_BYTES`` bytes)."""
        key = delta.tobytes()
        hit = self._bodies.pop(key, None)
        if hit is None:
            built = self.space.build(delta)
            z = np.asarray(built.healthy_z_range(self.task.healthy_z_range, follow_body=self.follow_body_height))
            hit = (built.model, z)
            size = int(built.model.nbuffer)
            while self._bodies and (
                len(self._bodies) >= _BODY_CACHE_SIZE
                or sum(int(m.nbuffer) for m, _ in self._bodies.values()) + size > BODY_CACHE_BYTES
            ):
                self._bodies.pop(next(iter(self._bodies)))  # least recently used first
        self._bodies[key] = hit
        return hit

    def _set_bodies(self, worlds: np.ndarray, deltas: np.ndarray) -> None:
        deltas = self.space.validate(deltas, batch=True)
        for w, d in zip(worlds, deltas, strict=True):
            if np.array_equal(d, self._delta[w]):
                continue  # the world already carries this body
            model, z = self._body(d)
            self.worlds.set_model(w, model)
            self._delta[w] = d
            self._z_range[w] = z
            self._init_qpos[w] = model.qpos0
            self._body_mass[w] = model.body_mass

    def _set_latency(self, worlds: np.ndarray, latency: np.ndarray) -> None:
        k = np.asarray(latency)
        if k.dtype.kind not in "iu" or (k < 0).any() or (k > self.max_latency).any():
            raise ValueError(
                f"latency must be ints in [0, max_latency = {self.max_latency}] control steps, "
                f"got {np.unique(k).tolist()}" + ("" if self.max_latency else " (make the env with max_latency)")
            )
        self._latency[worlds] = k

    def _delay(self, sent: np.ndarray, active: np.ndarray | None) -> np.ndarray:
        """The actions that reach the actuators this step (each world's sent ``latency`` steps ago,
        zero before its first one arrives), and ``sent`` queued (stepped worlds only)."""
        B = self.batch_size[0]
        k = self._latency
        applied = np.where((k == 0)[:, None], sent, self._sent[np.arange(B), np.maximum(k - 1, 0)])
        stepped = slice(None) if active is None else active
        queue = self._sent[stepped]
        queue[:, 1:] = queue[:, :-1].copy()
        queue[:, 0] = sent[stepped]
        self._sent[stepped] = queue
        return applied

    @property
    def latency(self) -> np.ndarray:
        """(B,) each world's action delay in control steps."""
        return self._latency.copy()

    def _state(self) -> dict[str, np.ndarray]:
        """The worlds' state fields and what a task may observe besides: each world's last action
        and its env steps since reset."""
        s = self.worlds.state
        s["last_action"] = self._last_action
        s["step_count"] = self._steps
        return s

    def _observe(self, observation: np.ndarray) -> np.ndarray:
        """The task's observation, and the body's ``delta / body_obs_scale`` after it if observed."""
        if self.body_obs_scale is None:
            return observation
        return np.concatenate([observation, self._delta / self.body_obs_scale], axis=-1)

    def _obs_td(self, observation: np.ndarray, terms: dict[str, np.ndarray] | None) -> dict:
        B = self.batch_size[0]
        # copies: a term may be a read-only view (dm_control's tolerance of a broadcast array)
        info = {k: torch.tensor(terms[k] if terms else np.zeros(B)) for k in self.task.info_keys}
        info["unstable"] = torch.as_tensor(self.worlds.unstable.copy())
        return {
            "observation": torch.as_tensor(observation, dtype=self._dtype),
            "info": TensorDict(info, batch_size=self.batch_size),
        }

    # ------------------------------------------------------------------ EnvBase
    def _reset(self, tensordict: TensorDictBase | None, **kwargs) -> TensorDictBase:
        B = self.batch_size[0]
        mask = None
        if tensordict is not None and "_reset" in tensordict.keys():
            mask = tensordict.get("_reset").reshape(B).cpu().numpy().astype(bool)
        worlds = np.arange(B) if mask is None else np.flatnonzero(mask)
        if tensordict is not None and DELTA_KEY in tensordict.keys(include_nested=True):
            delta = tensordict.get(DELTA_KEY).detach().cpu().numpy()
            self._set_bodies(worlds, self._check_width(delta).reshape(B, self.space.dim)[worlds])
        if self._latency_from_delta:  # the delta decides (a ("morph", "latency") the env reported is ignored)
            self._latency[worlds] = [self.space.latency_steps(self._delta[w]) for w in worlds]
        elif tensordict is not None and LATENCY_KEY in tensordict.keys(include_nested=True):
            self._set_latency(worlds, tensordict.get(LATENCY_KEY).reshape(B).cpu().numpy()[worlds])
        if self.max_latency:
            self._sent[worlds] = 0.0
        seeds = None
        if tensordict is not None and "episode_seed" in tensordict.keys():
            seeds = tensordict.get("episode_seed").reshape(B).cpu().numpy()[worlds]
        if seeds is None or (seeds < 0).all():
            qpos, qvel = self.task.reset_state(self._rng, self._init_qpos[worlds], self._nominal_model)
        else:  # per-episode reset noise: common random numbers across bodies
            qpos, qvel = np.empty((len(worlds), self.nq)), np.empty((len(worlds), self.nv))
            for k, (w, seed) in enumerate(zip(worlds, seeds, strict=True)):
                rng = self._rng if seed < 0 else np.random.default_rng(int(seed))
                q, v = self.task.reset_state(rng, self._init_qpos[w : w + 1], self._nominal_model)
                qpos[k], qvel[k] = q[0], v[0]
        self.worlds.reset(worlds, qpos, qvel)
        self.task.settle(self.worlds, worlds)
        self._steps[worlds] = 0
        self._last_action[worlds] = 0.0
        self._done[worlds] = False
        s = self._state()
        obs = self._observe(self.task.observation(s))
        out = self._obs_td(obs, None)
        zeros = torch.zeros(B, 1, dtype=torch.bool)
        out.update(done=zeros, terminated=zeros.clone(), truncated=zeros.clone())
        out[DELTA_KEY] = torch.as_tensor(self._delta.copy())
        if self.max_latency:
            out[LATENCY_KEY] = torch.as_tensor(self._latency.copy())
        out["episode_seed"] = torch.full((B,), -1, dtype=torch.int64)
        self._last_obs = obs
        return TensorDict(out, batch_size=self.batch_size, device=self.device)

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        raw = tensordict.get("action")
        if raw.is_complex():
            raise ValueError(f"action must be real, got {raw.dtype}")
        action = raw.detach().cpu().numpy().astype(np.float64)
        B = self.batch_size[0]
        if action.shape != (B, self.nu):
            raise ValueError(f"action must have shape ({B}, {self.nu}) for {self.robot}, got {tuple(action.shape)}")
        # a non-finite or absurd action (no actuator means |a| > MAX_ABS_ACTION) ends that world's
        # episode as unstable: never a NaN or infinite return
        bad_action = ~(np.isfinite(action) & (np.abs(action) <= MAX_ABS_ACTION)).all(axis=1)
        if bad_action.any():
            action = np.where(bad_action[:, None], 0.0, action)
        s = self.worlds.state
        frozen = self._done.copy() if self.freeze_done else None
        active = None if frozen is None or not frozen.any() else np.flatnonzero(~frozen)
        sent = action
        if self.max_latency:
            action = self._delay(sent, active)
        before = self.task.position(s, self._body_mass)
        self.task.advance(self.worlds, action, active)
        if active is None:
            self._last_action[:] = sent
        else:
            self._last_action[active] = sent[active]
        s = self._state()
        s["ctrl"] = action
        after = self.task.position(s, self._body_mass)
        dt = self._nominal_model.opt.timestep * self.task.frame_skip
        velocity = (after - before) / dt
        healthy = self.task.healthy(s, self._z_range)
        reward, terms = self.task.reward(s, action, velocity, healthy)
        unstable = self.worlds.unstable | bad_action
        if bad_action.any():
            self.worlds.unstable[bad_action] = True  # reported in info until the world is reset
        unstable = unstable | ~np.isfinite(reward)
        reward = np.where(np.isfinite(reward), reward, 0.0)
        unstable = unstable | ~np.isfinite(s["qpos"]).all(axis=1) | ~np.isfinite(s["qvel"]).all(axis=1)
        terminated = (~healthy & self.task.terminate_when_unhealthy) | unstable
        reward = np.where(unstable, 0.0, reward)
        self._steps += 1  # in place: s["step_count"] sees it
        truncated = self._steps >= self.task.max_episode_steps  # as Gymnasium's TimeLimit
        obs = self._observe(self.task.observation(s))
        if unstable.any():
            obs = np.nan_to_num(obs, nan=0.0, posinf=0.0, neginf=0.0)
        if active is not None:  # frozen worlds: nothing happened
            obs[frozen] = self._last_obs[frozen]
            reward = np.where(frozen, 0.0, reward)
            terminated = np.where(frozen, self._term_prev, terminated)
            truncated = np.where(frozen, self._trunc_prev, truncated)
            self._steps[frozen] -= 1
        self._last_obs = obs
        self._term_prev, self._trunc_prev = terminated, truncated
        self._done = terminated | truncated
        out = self._obs_td(obs, terms)
        term_t = torch.as_tensor(terminated).reshape(-1, 1)
        trunc_t = torch.as_tensor(truncated).reshape(-1, 1)
        out.update(
            reward=torch.as_tensor(reward, dtype=self._dtype).reshape(-1, 1),
            done=term_t | trunc_t,
            terminated=term_t,
            truncated=trunc_t,
        )
        return TensorDict(out, batch_size=self.batch_size, device=self.device)

    def _set_seed(self, seed: int | None) -> None:
        self._rng = np.random.default_rng(seed)

    def close(self, *, raise_if_closed: bool = True) -> None:
        self.worlds.close()
        super().close(raise_if_closed=raise_if_closed)
