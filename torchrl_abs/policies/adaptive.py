"""A policy that is blind to its body at deployment: it estimates the body from its own history.

Rapid Motor Adaptation (Kumar et al., RSS 2021), phase 2, on a policy that observes its body
(``ppo_train --observe-body true``, the *teacher*): a small network, the *estimator*, reads the
last ``history`` steps of the policy's own observations and actions and outputs an estimate
``z_hat`` of the body's ``delta / eps``; the teacher acts on the observation followed by
``z_hat`` instead of the true body. At deployment the policy needs nothing but the task's
observation::

    z_hat_t = tanh(estimator([o_{t-H+1}, a_{t-H}], ..., [o_t, a_{t-1}]))   # normalised o, a
    a_t     = teacher(o_t, z_hat_t)

The history starts as zeros (the teacher's mean observation and a zero action) at every episode
and is each world's own: :class:`AdaptiveAdapter` keeps it per world and forgets it at reset, as
for a recurrent policy. Like the project's other actors it is computed row by row, so an episode
does not depend on the batch it ran in; stochastic actions draw the teacher's Gaussian from the
episode's base noise. :func:`torchrl_abs.training.adaptation.train_adaptive` trains the estimator;
:func:`export_adaptive_torchscript` writes the whole policy as one TorchScript module that keeps
its history in a ``hidden_state`` buffer, as rsl_rl's recurrent policies do, so it runs in any
control loop (one call per control step, ``reset_memory()`` at an episode's start).

A policy file of an adaptive policy is a project policy file of version 2: the teacher's
``spec`` and ``actor_state``, and an ``adaptation`` record (history length, estimator sizes and
weights).
"""

from __future__ import annotations

import io
import os

import torch
from tensordict import TensorDict
from torch import nn

from torchrl_abs.io import atomic_write
from torchrl_abs.policies.actor import (
    ADAPTIVE_VERSION,
    POLICY_FORMAT,
    PolicySpec,
    actor_normalizer,
    load_policy_file,
    make_actor_from_payload,
    policy_digest,
    spec_record,
)
from torchrl_abs.policies.adapters import ActorAdapter, PolicyAdapter, export_torchscript

__all__ = [
    "AdaptiveAdapter",
    "AdaptivePolicy",
    "HistoryEstimator",
    "export_adaptive_torchscript",
    "load_adaptive",
    "min_history",
    "save_adaptive",
]

#: limits of a policy file's adaptation record (checked before anything is allocated)
MAX_HISTORY = 1000
MAX_CHANNELS = 1024
#: (kernel, stride) of the estimator's temporal convolutions (RMA's)
CONVOLUTIONS = ((8, 4), (5, 1), (5, 1))


def min_history() -> int:
    """The shortest history the convolutions fit in (one output step)."""
    length = 1
    for k, st in reversed(CONVOLUTIONS):
        length = (length - 1) * st + k
    return length


class HistoryEstimator(nn.Module):
    """``(B, H, step) -> (B, D)``: RMA's adaptation module, every layer a ``nn.Linear`` (a
    convolution is a linear layer on the unfolded windows)."""

    def __init__(self, step_dim: int, history: int, channels: int, out_dim: int):
        super().__init__()
        self.embed = nn.Linear(step_dim, channels)
        self.kernels = [k for k, _ in CONVOLUTIONS]
        self.strides = [st for _, st in CONVOLUTIONS]
        self.convs = nn.ModuleList(nn.Linear(channels * k, channels) for k, _ in CONVOLUTIONS)
        length = history
        for k, st in CONVOLUTIONS:
            length = (length - k) // st + 1
        self.out = nn.Linear(channels * length, out_dim)

    def forward(self, x: torch.Tensor, rowwise: bool = False) -> torch.Tensor:
        """``rowwise``: each row on its own (a batch of one), so that a row's output does not depend
        on the other rows (a batched matrix product rounds with the batch size); else batched."""
        if rowwise:
            return torch.cat([self._forward(x[i : i + 1]) for i in range(x.shape[0])]) if len(x) else self._forward(x)
        return self._forward(x)

    def _forward(self, x: torch.Tensor) -> torch.Tensor:
        B = x.shape[0]
        e = torch.tanh(self.embed(x))  # (B, H, C)
        for layer, k, st in zip(self.convs, self.kernels, self.strides, strict=True):
            windows = e.unfold(1, k, st)  # (B, L, C, k)
            e = torch.tanh(layer(windows.reshape(B, windows.shape[1], -1)))
        return self.out(e.reshape(B, -1))


class AdaptivePolicy(nn.Module):
    """A teacher that observes its body (``policy_spec.body_observation`` set) and the estimator of
    that body from the history.

    Args:
        teacher: a project actor whose observation ends with the body's ``delta / eps``
            (``load_policy`` of a ``--observe-body true`` run).
        history: H, steps of history the estimator reads (at least :func:`min_history`).
        channels: width of the estimator's embedding and convolutions.
        estimate_every: control steps between two estimates.

    Attributes (as for a loaded actor): ``robot``, ``policy_spec`` (what the policy observes at
    deployment: the task's observation only, ``body_observation`` None), ``teacher_spec``,
    ``config``, ``results``, ``path``, ``sha256``.
    """

    def __init__(self, teacher, *, history: int = 128, channels: int = 32, estimate_every: int = 4):
        super().__init__()
        spec = teacher.policy_spec
        if spec.body_observation is None:
            raise ValueError(
                "teacher: an adaptive policy is trained from a policy that observes its body "
                "(ppo_train --observe-body true); this one does not"
            )
        for name, value, lo, hi in (
            ("history", history, min_history(), MAX_HISTORY),
            ("channels", channels, 1, MAX_CHANNELS),
            ("estimate_every", estimate_every, 1, MAX_HISTORY),
        ):
            if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
                raise ValueError(f"{name} must be an int in [{lo}, {hi}], got {value!r}")
        self.teacher = teacher
        self.teacher_spec = spec
        self.body_attack, self.body_eps = spec.body_observation
        self.body_dim = int(teacher.body_dim)
        self.obs_dim = spec.obs_dim - self.body_dim
        self.act_dim = spec.act_dim
        self.history, self.channels, self.estimate_every = int(history), int(channels), int(estimate_every)
        self.step_dim = self.obs_dim + self.act_dim
        self.estimator = HistoryEstimator(self.step_dim, self.history, self.channels, self.body_dim)
        norm = actor_normalizer(teacher)
        low = torch.tensor(spec.action_low, dtype=torch.float32)
        high = torch.tensor(spec.action_high, dtype=torch.float32)
        self.register_buffer("obs_loc", norm.loc[: self.obs_dim].clone())
        self.register_buffer("obs_scale", norm.scale[: self.obs_dim].clone())
        self.obs_clip = float(norm.clip)
        self.register_buffer("act_mid", (high + low) / 2)
        self.register_buffer("act_half", (high - low) / 2)
        self.robot = getattr(teacher, "robot", None)
        self.policy_spec = PolicySpec(
            obs_dim=self.obs_dim,
            act_dim=spec.act_dim,
            action_low=spec.action_low,
            action_high=spec.action_high,
            hidden=spec.hidden,
            activation=spec.activation,
            init_log_std=spec.init_log_std,
            mute_constant_obs=spec.mute_constant_obs,
            body_observation=None,
        )
        self.config, self.results, self.path, self.sha256 = {}, {}, None, None

    def record(self, observation: torch.Tensor, prev_action: torch.Tensor) -> torch.Tensor:
        """One step of history, ``(B, obs + act)``: the observation normalised as the teacher
        normalises it, the previous action mapped to [-1, 1]."""
        o = ((observation.to(torch.float64) - self.obs_loc) / self.obs_scale).clamp(-self.obs_clip, self.obs_clip)
        a = (prev_action.to(torch.float32) - self.act_mid) / self.act_half
        return torch.cat([o.to(torch.float32), a], dim=-1)

    def estimate(self, history: torch.Tensor, *, rowwise: bool = True) -> torch.Tensor:
        """``z_hat`` (B, D) in [-1, 1] from histories (B, H, obs + act)."""
        return torch.tanh(self.estimator(history.to(torch.float32), rowwise=rowwise))

    def teacher_input(self, observation: torch.Tensor, z: torch.Tensor) -> torch.Tensor:
        return torch.cat([observation.to(z.dtype), z], dim=-1)

    def as_adapter(self, *, deterministic: bool = False) -> AdaptiveAdapter:
        """What :func:`~torchrl_abs.policies.adapters.as_policy` runs."""
        return AdaptiveAdapter(self, deterministic=deterministic)

    def torchscript_module(self) -> nn.Module:
        """The deterministic policy as one module keeping its history (:func:`export_torchscript`)."""
        return _AdaptiveModule(self).eval()

    def adaptation_record(self) -> dict:
        return {
            "history": self.history,
            "channels": self.channels,
            "estimate_every": self.estimate_every,
            "estimator_state": {k: v.detach().cpu().clone() for k, v in self.estimator.state_dict().items()},
        }


class AdaptiveAdapter(PolicyAdapter):
    """Runs an :class:`AdaptivePolicy` in the evaluators: each world's history, reset per episode.

    ``rowwise=False`` computes the estimator with plain matrix products (faster; an episode then
    depends on its batch up to float rounding): training's data collection uses it.
    ``last_history`` and ``last_estimate`` hold each world's history and current estimate at the
    last call (what the training loop regresses on).
    """

    kind = "torchrl-abs-adaptive"

    def __init__(self, policy: AdaptivePolicy, *, deterministic: bool = False, rowwise: bool = True):
        self.policy = policy
        self.teacher = ActorAdapter(policy.teacher, deterministic=deterministic)
        self.robot = policy.robot
        self.obs_dim, self.act_dim = policy.obs_dim, policy.act_dim
        self.noise = self.teacher.noise
        self.rowwise = bool(rowwise)
        self.batch_invariant = self.rowwise
        self.path, self.sha256 = policy.path, policy.sha256
        self.body_observation = None  # blind: the estimate replaces the body
        self._history: torch.Tensor | None = None
        self._prev: torch.Tensor | None = None
        self.last_history: torch.Tensor | None = None
        self.last_estimate: torch.Tensor | None = None
        #: (B, D) the true ``delta / eps`` to act on instead of the estimate (training's first
        #: rollouts act as the teacher does); ``None``: act on the estimate
        self.oracle: torch.Tensor | None = None

    def describe(self) -> dict:
        p = self.policy
        return {
            **super().describe(),
            "history": p.history,
            "estimates_body": [p.body_attack, p.body_eps],
            "rowwise": self.rowwise,
        }

    def _ensure(self, num_worlds: int) -> None:
        if self._history is None or self._history.shape[0] != num_worlds:
            p = self.policy
            self._history = torch.zeros(num_worlds, p.history, p.step_dim)
            self._prev = p.act_mid.expand(num_worlds, p.act_dim).clone()
            self._z = torch.zeros(num_worlds, p.body_dim)
            self._age = torch.zeros(num_worlds, dtype=torch.long)

    def reset(self, worlds, num_worlds):
        self._ensure(int(num_worlds))
        w = torch.as_tensor(worlds, dtype=torch.long)
        self._history[w] = 0.0
        self._prev[w] = self.policy.act_mid
        self._z[w] = 0.0
        self._age[w] = 0

    @torch.no_grad()
    def actions(self, observation, base_noise):
        B = observation.shape[0]
        self._ensure(B)
        p = self.policy
        rec = p.record(observation, self._prev)
        self._history = torch.cat([self._history[:, 1:], rec[:, None]], dim=1)
        due = self._age % p.estimate_every == 0
        if due.all():
            self._z = p.estimate(self._history, rowwise=self.rowwise)
        elif due.any():
            self._z[due] = p.estimate(self._history[due], rowwise=self.rowwise)
        self._age += 1
        z = self._z
        acted = z if self.oracle is None else self.oracle.to(z.dtype)
        action = self.teacher.actions(p.teacher_input(observation, acted), base_noise)
        self._prev = action.to(torch.float32).clone()
        self.last_history, self.last_estimate = self._history, z
        return action


# ---------------------------------------------------------------------- files
def save_adaptive(path: str | os.PathLike, policy: AdaptivePolicy, *, config=None, results=None) -> str:
    """Write an adaptive policy file (version 2; atomically)."""
    teacher = policy.teacher
    payload = {
        "format": POLICY_FORMAT,
        "version": ADAPTIVE_VERSION,
        "robot": policy.robot,
        "spec": spec_record(policy.teacher_spec),
        "actor_state": {k: v.detach().cpu().clone() for k, v in teacher.state_dict().items()},
        "adaptation": policy.adaptation_record(),
        "config": dict(config or {}),
        "results": dict(results or {}),
    }
    buffer = io.BytesIO()
    torch.save(payload, buffer)
    return atomic_write(os.fspath(path), buffer.getvalue())


def load_adaptive(path: str | os.PathLike, *, deterministic: bool = False, robot: str | None = None) -> AdaptivePolicy:
    """The :class:`AdaptivePolicy` of a version-2 policy file, every field checked first."""
    path = os.fspath(path)
    payload = load_policy_file(path)
    adaptation = payload.get("adaptation")
    if not isinstance(adaptation, dict):
        raise ValueError(f"policy file {path} is not an adaptive policy (it has no 'adaptation' record)")
    if robot is not None and payload["robot"] != robot:
        raise ValueError(f"policy {path} is for robot {payload['robot']!r}, not {robot!r}")
    teacher = make_actor_from_payload(path, payload, deterministic=deterministic)
    if teacher.policy_spec.body_observation is None:
        raise ValueError(f"policy file {path}: an adaptive policy's teacher must observe its body")
    try:
        sizes = {k: adaptation[k] for k in ("history", "channels", "estimate_every")}
        state = adaptation["estimator_state"]
    except (KeyError, TypeError) as e:
        raise ValueError(f"policy file {path}: malformed adaptation record (no {e})") from None
    try:
        policy = AdaptivePolicy(teacher, **sizes)
    except ValueError as e:
        raise ValueError(f"policy file {path}: adaptation record: {e}") from None
    if not isinstance(state, dict) or not all(isinstance(v, torch.Tensor) for v in state.values()):
        raise ValueError(f"policy file {path}: the estimator's state is not a state dict of tensors")
    try:
        policy.estimator.load_state_dict(state)
    except RuntimeError as e:
        raise ValueError(f"policy file {path}: the estimator does not match its sizes: {e}") from None
    if not all(torch.isfinite(v).all() for v in state.values()):
        raise ValueError(f"policy file {path} holds non-finite estimator weights")
    policy.eval()
    policy.requires_grad_(False)
    policy.config, policy.results = payload.get("config", {}), payload.get("results", {})
    policy.path, policy.sha256 = path, policy_digest(path)
    return policy


# ---------------------------------------------------------------------- TorchScript
class _AdaptiveModule(nn.Module):
    """The deterministic adaptive policy as one module with its memory in ``hidden_state``
    ``(1, B, H * (obs + act) + act + D + 1)``: the history, the last action, the last estimate
    and the steps since the episode's start (rsl_rl's convention, so
    :class:`~torchrl_abs.policies.adapters.RecurrentModuleAdapter` runs it batched)."""

    def __init__(self, policy: AdaptivePolicy):
        super().__init__()
        teacher = policy.teacher
        self.history, self.step_dim = policy.history, policy.step_dim
        self.obs_dim, self.act_dim, self.body_dim = policy.obs_dim, policy.act_dim, policy.body_dim
        self.estimate_every = policy.estimate_every
        self.obs_clip = policy.obs_clip
        self.register_buffer("obs_loc", policy.obs_loc.clone())
        self.register_buffer("obs_scale", policy.obs_scale.clone())
        self.register_buffer("act_mid", policy.act_mid.clone())
        self.register_buffer("act_half", policy.act_half.clone())
        est = policy.estimator
        self.embed = _copy(est.embed)
        self.convs = nn.ModuleList(_copy(layer) for layer in est.convs)
        self.kernels, self.strides = list(est.kernels), list(est.strides)
        self.out = _copy(est.out)
        norm = actor_normalizer(teacher)
        self.register_buffer("t_loc", norm.loc.clone())
        self.register_buffer("t_scale", norm.scale.clone())
        self.t_clip = float(norm.clip)
        self.net = _plain(teacher.module[0].module[1].net)
        probe = teacher.get_dist(TensorDict({"observation": torch.zeros(1, policy.teacher_spec.obs_dim)}, [1]))
        loc = torch.zeros(policy.act_dim)
        scale = torch.ones(policy.act_dim)
        for t in probe.transforms:  # the affine maps after tanh, composed
            if "Tanh" not in type(t).__name__:
                loc, scale = t.loc + t.scale * loc, t.scale * scale
        self.register_buffer("a_loc", torch.as_tensor(loc, dtype=torch.float32).expand(policy.act_dim).clone())
        self.register_buffer("a_scale", torch.as_tensor(scale, dtype=torch.float32).expand(policy.act_dim).clone())
        self.register_buffer("hidden_state", torch.zeros(1, 1, self._width()))
        self.reset_memory()

    def _width(self) -> int:
        return self.history * self.step_dim + self.act_dim + self.body_dim + 1

    def _estimate(self, hist: torch.Tensor) -> torch.Tensor:
        B = hist.shape[0]
        e = torch.tanh(self.embed(hist))
        i = 0
        for layer in self.convs:
            windows = e.unfold(1, self.kernels[i], self.strides[i])
            e = torch.tanh(layer(windows.reshape(B, windows.shape[1], -1)))
            i += 1
        return torch.tanh(self.out(e.reshape(B, -1)))

    def forward(self, observation: torch.Tensor) -> torch.Tensor:
        B = observation.shape[0]
        HS = self.history * self.step_dim
        A, D = self.act_dim, self.body_dim
        mem = self.hidden_state[0]
        hist = mem[:, :HS].reshape(B, self.history, self.step_dim)
        prev = mem[:, HS : HS + A]
        z = mem[:, HS + A : HS + A + D]
        age = mem[:, HS + A + D]
        o = ((observation.to(torch.float64) - self.obs_loc) / self.obs_scale).clamp(-self.obs_clip, self.obs_clip)
        rec = torch.cat([o.to(torch.float32), (prev - self.act_mid) / self.act_half], dim=-1)
        hist = torch.cat([hist[:, 1:], rec.unsqueeze(1)], dim=1)
        due = torch.remainder(age, float(self.estimate_every)) == 0
        z = torch.where(due.unsqueeze(-1), self._estimate(hist), z)
        x = torch.cat([observation.to(torch.float32), z], dim=-1)
        x = ((x.to(torch.float64) - self.t_loc) / self.t_scale).clamp(-self.t_clip, self.t_clip).to(torch.float32)
        action = self.a_loc + self.a_scale * torch.tanh(self.net(x))
        memory = torch.cat([hist.reshape(B, HS), action, z, (age + 1).unsqueeze(-1)], dim=-1)
        self.hidden_state.copy_(memory.unsqueeze(0))
        return action

    @torch.jit.export
    def reset_memory(self) -> None:
        HS = self.history * self.step_dim
        self.hidden_state.zero_()
        self.hidden_state[:, :, HS : HS + self.act_dim] = self.act_mid


def _copy(layer: nn.Linear) -> nn.Linear:
    out = nn.Linear(layer.in_features, layer.out_features)
    out.load_state_dict(layer.state_dict())
    return out


def _plain(module: nn.Module) -> nn.Sequential:
    """A copy of an MLP as a plain ``nn.Sequential`` of its Linear and activation layers (scriptable)."""
    layers = [m for m in module.modules() if not list(m.children())]
    return nn.Sequential(*[_copy(m) if isinstance(m, nn.Linear) else type(m)() for m in layers])


def export_adaptive_torchscript(policy: AdaptivePolicy, path: str) -> str:
    """Write the deterministic adaptive policy as a TorchScript file that takes one step's plain
    observation ``(B, obs)`` and keeps its history inside (``hidden_state``; ``reset_memory()``
    at an episode's start). ``torchscript:PATH`` runs it in the evaluators; the same as
    :func:`~torchrl_abs.policies.adapters.export_torchscript`."""
    return export_torchscript(policy, path)
