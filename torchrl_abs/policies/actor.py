"""The project's own policies: actor/critic construction, frozen observation statistics, one file per policy.

A policy file holds the actor's weights, the observation statistics it was trained with,
its architecture, the robot id, the training config and results, in plain tensors and
Python values, so it loads with ``torch.load(weights_only=True)``::

    >>> import torch
    >>> from tensordict import TensorDict
    >>> from torchrl_abs import load_policy
    >>> policy = load_policy("walker2d")                 # a shipped policy, by robot name
    >>> obs = torch.zeros(17)                            # a raw Gymnasium Walker2d-v5 observation
    >>> td = policy(TensorDict({"observation": obs}, []))
    >>> td["action"].shape, bool(td["action"].abs().max() <= 1.0)   # in the action bounds
    (torch.Size([6]), True)

The observation normaliser is the first layer of the actor (and of the critic): an
evaluated or attacked policy always sees the statistics it was trained with, because they
travel inside it and only :meth:`ObservationNormalizer.update` (called by the training loop)
changes them.
"""

from __future__ import annotations

import hashlib
import itertools
import math
import os
import pickle
import re
from dataclasses import dataclass
from typing import Any

import torch
from tensordict.nn import InteractionType, TensorDictModule
from torch import nn
from torchrl.modules import MLP, ProbabilisticActor, TanhNormal, ValueOperator

from torchrl_abs.assets.policies import shipped_policies
from torchrl_abs.morphology import ATTACKS, BodyShapeSpace, body_model
from torchrl_abs.robots import get_task

__all__ = [
    "ADAPTIVE_VERSION",
    "LOG_STD_RANGE",
    "POLICY_FORMAT",
    "GaussianHead",
    "ObservationNormalizer",
    "PolicySpec",
    "actor_log_std",
    "actor_normalizer",
    "load_actor",
    "load_policy_file",
    "make_actor",
    "make_actor_from_payload",
    "make_critic",
    "policy_digest",
    "save_policy",
    "shipped_policies",
    "spec_record",
]

POLICY_FORMAT = "torchrl-abs-policy"
#: the range the Gaussian's log std is clamped to when it acts (and training's cap must lie in)
LOG_STD_RANGE = (-5.0, 2.0)
POLICY_VERSION = 1
#: version of an adaptive policy's file (:mod:`torchrl_abs.policies.adaptive`): a version-1 file
#: and an ``adaptation`` record; readers of version 1 only refuse it instead of misreading it
ADAPTIVE_VERSION = 2
_ACTIVATIONS = {"tanh": nn.Tanh, "relu": nn.ReLU, "elu": nn.ELU}


class ObservationNormalizer(nn.Module):
    """``clip((obs - loc) / scale, -clip, clip)`` with running statistics held as buffers.

    The statistics only change through :meth:`update`; in evaluation they are frozen.

    ``mute_constant``: features that never varied in training (std below 1e-4 of their
    magnitude) come out as 0 instead of ``(obs - loc) / sqrt(eps)``. Humanoid's observation
    holds each body's mass (in ``cinert``): constant in training, so without muting a body 0.2%
    longer moves those inputs by ~10^4 standard deviations (clipped to 10), and the policy
    falls for a reason that has nothing to do with its gait.
    """

    def __init__(self, dim: int, clip: float = 10.0, eps: float = 1e-8, mute_constant: bool = False):
        super().__init__()
        self.clip, self.eps = float(clip), float(eps)
        self.mute_constant = bool(mute_constant)
        self.register_buffer("loc", torch.zeros(dim, dtype=torch.float64))
        self.register_buffer("var", torch.ones(dim, dtype=torch.float64))
        self.register_buffer("count", torch.tensor(eps, dtype=torch.float64))

    @torch.no_grad()
    def update(self, obs: torch.Tensor) -> None:
        """Merge a batch ``(..., dim)`` into the running mean and variance (Chan et al.)."""
        x = obs.reshape(-1, obs.shape[-1]).to(torch.float64)
        n = x.shape[0]
        if n == 0:
            return
        mean, var = x.mean(0), x.var(0, unbiased=False)
        total = self.count + n
        delta = mean - self.loc
        self.loc += delta * n / total
        self.var.copy_((self.var * self.count + var * n + delta.square() * self.count * n / total) / total)
        self.count.copy_(total)

    @property
    def scale(self) -> torch.Tensor:
        scale = torch.sqrt(self.var + self.eps)
        if self.mute_constant:
            constant = self.var.sqrt() <= 1e-4 * (1.0 + self.loc.abs())
            scale = torch.where(constant, torch.full_like(scale, torch.inf), scale)
        return scale

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        """Normalised observation as float32 (the networks' dtype), whatever the input dtype:
        Gymnasium's raw observations are float64."""
        z = (obs.to(torch.float64) - self.loc) / self.scale
        return z.clamp(-self.clip, self.clip).to(torch.float32)


class GaussianHead(nn.Module):
    """loc from an MLP, a state-independent learned log-std."""

    def __init__(self, net: nn.Module, act_dim: int, init_log_std: float):
        super().__init__()
        self.net = net
        self.log_std = nn.Parameter(torch.full((act_dim,), float(init_log_std)))

    def forward(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        loc = self.net(obs)
        scale = self.log_std.clamp(*LOG_STD_RANGE).exp().expand_as(loc)
        return loc, scale


@dataclass(frozen=True)
class PolicySpec:
    """Architecture of a policy (saved in the file)."""

    obs_dim: int
    act_dim: int
    action_low: tuple[float, ...]
    action_high: tuple[float, ...]
    hidden: tuple[int, ...] = (64, 64)
    activation: str = "tanh"
    init_log_std: float = -0.5
    #: the normaliser outputs 0 for features constant in training (see ObservationNormalizer);
    #: False in policy files written before it existed.
    mute_constant_obs: bool = False
    #: ``(attack, eps)`` if the policy observes its own body: its observation ends with the body's
    #: ``delta / eps`` in that body-shape space (``ppo_train --observe-body``); ``None``: it does not.
    body_observation: tuple[str, float] | None = None

    def __post_init__(self):
        if self.activation not in _ACTIVATIONS:
            raise ValueError(f"activation must be one of {list(_ACTIVATIONS)}, got {self.activation!r}")
        if len(self.action_low) != self.act_dim or len(self.action_high) != self.act_dim:
            raise ValueError("action_low / action_high must have act_dim entries")


def _mlp(in_dim: int, out_dim: int, spec: PolicySpec, last_scale: float) -> nn.Module:
    net = MLP(
        in_features=in_dim,
        out_features=out_dim,
        num_cells=list(spec.hidden),
        activation_class=_ACTIVATIONS[spec.activation],
    )
    for layer in net.modules():
        if isinstance(layer, nn.Linear):
            nn.init.orthogonal_(layer.weight, gain=2**0.5)
            nn.init.zeros_(layer.bias)
    last = [m for m in net.modules() if isinstance(m, nn.Linear)][-1]
    nn.init.orthogonal_(last.weight, gain=last_scale)
    return net


def make_actor(
    spec: PolicySpec, normalizer: ObservationNormalizer | None = None, *, deterministic: bool = False
) -> ProbabilisticActor:
    """``"observation"`` (raw) -> ``"action"`` in the bounds, a TanhNormal policy."""
    normalizer = normalizer or ObservationNormalizer(spec.obs_dim, mute_constant=spec.mute_constant_obs)
    head = GaussianHead(_mlp(spec.obs_dim, spec.act_dim, spec, 0.01), spec.act_dim, spec.init_log_std)
    module = TensorDictModule(nn.Sequential(normalizer, head), in_keys=["observation"], out_keys=["loc", "scale"])
    return ProbabilisticActor(
        module,
        in_keys=["loc", "scale"],
        out_keys=["action"],
        distribution_class=TanhNormal,
        distribution_kwargs={
            "low": torch.tensor(spec.action_low, dtype=torch.float32),
            "high": torch.tensor(spec.action_high, dtype=torch.float32),
        },
        return_log_prob=True,
        default_interaction_type=InteractionType.DETERMINISTIC if deterministic else InteractionType.RANDOM,
    )


def make_critic(spec: PolicySpec, normalizer: ObservationNormalizer) -> ValueOperator:
    """State-value network sharing the actor's normaliser."""
    return ValueOperator(nn.Sequential(normalizer, _mlp(spec.obs_dim, 1, spec, 1.0)), in_keys=["observation"])


def actor_normalizer(actor: ProbabilisticActor) -> ObservationNormalizer:
    """The normaliser inside an actor built by :func:`make_actor`."""
    for m in actor.modules():
        if isinstance(m, ObservationNormalizer):
            return m
    raise ValueError("the actor has no ObservationNormalizer")


def actor_log_std(actor: ProbabilisticActor) -> nn.Parameter:
    """The learned log std (one per action dim) of an actor built by :func:`make_actor`."""
    for m in actor.modules():
        if isinstance(m, GaussianHead):
            return m.log_std
    raise ValueError("the actor has no Gaussian head")


# ---------------------------------------------------------------------- files
def save_policy(
    path: str | os.PathLike, actor: ProbabilisticActor, spec: PolicySpec, *, robot: str, config=None, results=None
) -> str:
    """Write one policy file (atomically: a killed run never leaves half a file)."""
    payload = {
        "format": POLICY_FORMAT,
        "version": POLICY_VERSION,
        "robot": robot,
        "spec": spec_record(spec),
        "actor_state": {k: v.detach().cpu().clone() for k, v in actor.state_dict().items()},
        "config": dict(config or {}),
        "results": dict(results or {}),
    }
    path = os.fspath(path)
    tmp = path + ".tmp"
    torch.save(payload, tmp)
    os.replace(tmp, path)
    return path


def spec_record(spec: PolicySpec) -> dict:
    """A :class:`PolicySpec` as a policy file stores it (plain lists and numbers)."""
    return {
        "obs_dim": spec.obs_dim,
        "act_dim": spec.act_dim,
        "action_low": list(spec.action_low),
        "action_high": list(spec.action_high),
        "hidden": list(spec.hidden),
        "activation": spec.activation,
        "init_log_std": spec.init_log_std,
        "mute_constant_obs": spec.mute_constant_obs,
        "body_observation": None if spec.body_observation is None else list(spec.body_observation),
    }


def _unsafe_file_message(path: str, error: Exception) -> str:
    """One line for a file that ``torch.load(weights_only=True)`` refuses: it names the file and
    what it would have unpickled, and recommends no unsafe load."""
    found = re.search(r"GLOBAL ([\w.]+)", str(error))
    what = f" ({found.group(1)})" if found else ""
    return (
        f"policy file {path} holds pickled code or objects{what}, not only tensors and plain values: refused, "
        "policy files are read with torch.load(weights_only=True), which runs no code from them"
    )


def load_policy_file(path: str | os.PathLike) -> dict[str, Any]:
    """Read and check a policy file; ``ValueError`` naming the problem if it is not one."""
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise ValueError(f"policy file not found: {path}")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as e:
        if re.search(r"GLOBAL|Unsupported global", str(e)):  # a class or function to run: never run, never advised
            raise ValueError(_unsafe_file_message(path, e)) from None
        found = re.search(r"WeightsUnpickler error: \s*(.+)", str(e))  # bytes that are no pickle at all
        reason = found.group(1).strip().splitlines()[0] if found else "not a PyTorch file"
        raise ValueError(f"policy file {path} is corrupt or not a torchrl-abs policy: {reason[:200]}") from None
    except Exception as e:  # a truncated or foreign file
        first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise ValueError(f"policy file {path} is corrupt or not a torchrl-abs policy: {first[:200]}") from None
    if not isinstance(payload, dict) or payload.get("format") != POLICY_FORMAT:
        raise ValueError(f"{path} is not a torchrl-abs policy file (format != {POLICY_FORMAT!r})")
    if payload.get("version") not in (POLICY_VERSION, ADAPTIVE_VERSION):
        raise ValueError(
            f"{path}: policy file version {payload.get('version')} is not supported "
            f"({POLICY_VERSION}, or {ADAPTIVE_VERSION} for adaptive policies)"
        )
    if (payload.get("version") == ADAPTIVE_VERSION) != ("adaptation" in payload):
        raise ValueError(f"{path}: a version {ADAPTIVE_VERSION} policy file, and only one, has an 'adaptation' record")
    for key in ("robot", "spec", "actor_state"):
        if key not in payload:
            raise ValueError(f"policy file {path} lacks {key!r}")
    return payload


def policy_digest(path: str | os.PathLike) -> str:
    """SHA-256 of a policy file: what a result records to name the exact policy it measured."""
    with open(path, "rb") as f:
        return hashlib.sha256(f.read()).hexdigest()


#: largest hidden layer a policy file may declare (checked before anything is allocated)
MAX_HIDDEN = 4096


def _checked_spec(path: str, payload: dict) -> PolicySpec:
    """The file's :class:`PolicySpec`, every field checked against the file and its robot first."""
    s = payload["spec"]
    if not isinstance(s, dict):
        raise ValueError(f"policy file {path}: 'spec' is not a mapping")
    missing = [k for k in ("obs_dim", "act_dim", "action_low", "action_high", "hidden", "activation") if k not in s]
    if missing:
        raise ValueError(f"policy file {path}: spec lacks {missing}")
    try:
        obs_dim, act_dim = int(s["obs_dim"]), int(s["act_dim"])
        hidden = tuple(int(h) for h in s["hidden"])
        low, high = tuple(float(x) for x in s["action_low"]), tuple(float(x) for x in s["action_high"])
    except (TypeError, ValueError) as e:
        raise ValueError(f"policy file {path}: malformed spec ({e})") from None

    bounds_ok = all(math.isfinite(a) and math.isfinite(b) and a < b for a, b in zip(low, high, strict=False))
    if len(low) != act_dim or len(high) != act_dim or not bounds_ok:
        raise ValueError(
            f"policy file {path}: action_low / action_high must be {act_dim} finite pairs with low < high, "
            f"got {list(low)} / {list(high)}"
        )
    if not (1 <= obs_dim <= 100_000 and 1 <= act_dim <= 10_000 and all(1 <= h <= MAX_HIDDEN for h in hidden)):
        raise ValueError(
            f"policy file {path}: implausible sizes (obs_dim {obs_dim}, act_dim {act_dim}, hidden {list(hidden)}; "
            f"hidden layers up to {MAX_HIDDEN})"
        )
    state = payload["actor_state"]
    if not isinstance(state, dict) or not all(isinstance(v, torch.Tensor) for v in state.values()):
        raise ValueError(f"policy file {path}: 'actor_state' is not a state dict of tensors")
    widths = [obs_dim, *hidden, act_dim]
    weights = [v for k, v in state.items() if k.endswith("weight") and v.ndim == 2]
    if [tuple(w.shape) for w in weights] != [(b, a) for a, b in itertools.pairwise(widths)]:
        raise ValueError(f"policy file {path} does not match its architecture (spec {widths}, weights differ)")
    robot = payload["robot"]
    body = _checked_body_observation(path, s.get("body_observation"))
    try:
        model = body_model(robot).model
        want_obs, want_act = get_task(robot).obs_dim(model.nq, model.nv, model.nbody), model.nu
        if body is not None:  # the body's delta follows the task's observation
            want_obs += BodyShapeSpace(robot, body[0], body[1]).dim
    except ValueError:
        want_obs = want_act = None  # a robot this installation does not know: checked when it runs
    if want_obs is not None and (obs_dim, act_dim) != (want_obs, want_act):
        raise ValueError(
            f"policy file {path} is labelled robot {robot!r}, whose observation has {want_obs} and action "
            f"{want_act} entries, but the policy takes {obs_dim} and gives {act_dim}"
        )
    return PolicySpec(
        obs_dim=obs_dim,
        act_dim=act_dim,
        action_low=low,
        action_high=high,
        hidden=hidden,
        activation=s["activation"],
        init_log_std=float(s.get("init_log_std", -0.5)),
        mute_constant_obs=bool(s.get("mute_constant_obs", False)),
        body_observation=body,
    )


def _checked_body_observation(path: str, value) -> tuple[str, float] | None:
    if value is None:
        return None

    try:
        attack, eps = value
        eps = float(eps)
    except (TypeError, ValueError):
        raise ValueError(f"policy file {path}: body_observation must be [attack, eps], got {value!r}") from None
    if attack not in ATTACKS or not 0 < eps < 1:
        raise ValueError(f"policy file {path}: body_observation must be [one of {list(ATTACKS)}, eps in (0, 1)]")
    return (attack, eps)


def load_actor(path: str | os.PathLike, *, deterministic: bool = False, robot: str | None = None) -> ProbabilisticActor:
    """The actor of a project policy file (:func:`save_policy`), every field checked first.

    The returned module also has ``.robot``, ``.policy_spec``, ``.config``, ``.results``, ``.path``
    and ``.sha256`` (:func:`policy_digest` of the file). :func:`torchrl_abs.policies.load_policy`
    loads any policy (shipped names, adaptive, TorchScript and SB3 files too).
    """
    path = os.fspath(path)
    payload = load_policy_file(path)
    if "adaptation" in payload:
        raise ValueError(f"{path} is an adaptive policy: load it with torchrl_abs.load_policy")
    if robot is not None and payload["robot"] != robot:
        raise ValueError(f"policy {path} is for robot {payload['robot']!r}, not {robot!r}")
    actor = make_actor_from_payload(path, payload, deterministic=deterministic)
    actor.config, actor.results, actor.path = payload.get("config", {}), payload.get("results", {}), path
    actor.sha256 = policy_digest(path)
    return actor


def make_actor_from_payload(path: str, payload: dict, *, deterministic: bool = False) -> ProbabilisticActor:
    """The checked actor of a read policy file (``path`` names it in errors), with ``.robot``,
    ``.policy_spec`` and ``.body_dim`` (entries of the body's delta at the end of its observation)."""
    spec = _checked_spec(path, payload)
    actor = make_actor(spec, deterministic=deterministic)
    try:
        actor.load_state_dict(payload["actor_state"])
    except RuntimeError as e:
        raise ValueError(f"policy file {path} does not match its architecture: {e}") from None
    if not all(torch.isfinite(t).all() for t in actor.state_dict().values() if t.is_floating_point()):
        raise ValueError(f"policy file {path} holds non-finite (NaN or infinite) weights or statistics")
    actor.eval()
    actor.requires_grad_(False)  # a loaded policy is for evaluation: its actions carry no graph
    actor.robot, actor.policy_spec = payload["robot"], spec
    body = spec.body_observation
    actor.body_dim = 0 if body is None else BodyShapeSpace(payload["robot"], body[0], body[1]).dim
    return actor
