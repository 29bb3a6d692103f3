"""Policies from anywhere, behind one small protocol that the :class:`~torchrl_abs.evaluation.Evaluator` calls.

A policy adapter maps a batch of raw observations to actions, given each world's standard-normal
base noise for this step (drawn from the episode's seed)::

    actions = adapter.actions(observation, base_noise)   # (B, obs) float32, (B, act) -> (B, act)

A stochastic policy whose Gaussian the adapter can reach turns the base noise into its action
noise (``noise == "episode"``): an episode's actions then depend only on its seed, so common
random numbers and reproducible runs hold for it as for the project's own policies. A policy
that samples inside itself (``noise == "own"``) is stochastic but not reproducible per episode;
a deterministic one ignores the noise (``noise == "none"``). Results record which.

:func:`as_policy` wraps what a user has:

- the project's own actors (:func:`~torchrl_abs.policies.load_policy`, ``make_actor``), computed
  row by row so that an episode does not depend on the batch it ran in (``batch_invariant``);
- any TorchRL ``TensorDictModule`` / ``ProbabilisticActor`` reading ``"observation"`` and
  writing ``"action"``;
- any ``torch.nn.Module`` (TorchScript included) mapping observations to actions;
- a Stable-Baselines3 model (PPO, SAC, TD3), with its ``VecNormalize`` statistics;
- a plain callable on numpy arrays, ``(B, obs) -> (B, act)``.

Files load by a prefix in the policy name (``--policy`` of every recipe): ``torchscript:PATH``,
``sb3:PATH`` (``sb3:PATH?vecnormalize=STATS.pkl``; an RL Zoo agent folder, or a zip beside its
``<env>/`` folder, brings its statistics and observation wrappers: :mod:`torchrl_abs.policies.zoo`),
``onnx:PATH`` (onnxruntime: :mod:`torchrl_abs.policies.onnx_policy`), or a project policy file /
shipped name.
Other policies than the project's own give the same result on every batch layout up to float
rounding (their matrix products round with the batch size); Ray runs of them agree with local
runs to that rounding, not bit for bit.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import warnings
import zipfile
from collections.abc import Callable

import numpy as np
import torch
from tensordict import TensorDict
from tensordict.nn import TensorDictModuleBase

from torchrl_abs.io import atomic_write
from torchrl_abs.policies.actor import LOG_STD_RANGE, GaussianHead
from torchrl_abs.policies.sb3_files import read_sb3_model, read_vecnormalize
from torchrl_abs.policies.zoo import find_zoo_agent

__all__ = [
    "ActorAdapter",
    "CallableAdapter",
    "ModuleAdapter",
    "PolicyAdapter",
    "RecurrentModuleAdapter",
    "SB3Adapter",
    "TensorDictAdapter",
    "as_policy",
    "export_torchscript",
    "load_sb3",
    "load_torchscript",
]


def file_digest(*paths: str) -> str:
    """SHA-256 over the files that make a policy (e.g. an SB3 zip and its VecNormalize statistics)."""
    h = hashlib.sha256()
    for path in paths:
        with open(path, "rb") as f:
            h.update(f.read())
    return h.hexdigest()


class PolicyAdapter:
    """Base of the adapters: the sizes, how the policy draws its noise, and where it came from.

    Attributes:
        robot: the robot the policy is for, when known (``None``: checked by sizes only).
        obs_dim, act_dim: sizes of observation and action (``None`` until first checked).
        noise: ``"episode"``, ``"own"`` or ``"none"`` (see the module docstring).
        batch_invariant: an episode's actions do not depend on the other rows of the batch.
        path, sha256: the file the policy was loaded from and its digest (``None`` for objects).
        body_observation: ``(attack, eps)`` if the policy observes its own body (its observation
            ends with the body's ``delta / eps``), else ``None``.
    """

    robot: str | None = None
    obs_dim: int | None = None
    act_dim: int | None = None
    noise: str = "none"
    batch_invariant: bool = False
    path: str | None = None
    sha256: str | None = None
    kind: str = "policy"
    body_observation: tuple[str, float] | None = None

    def actions(self, observation: torch.Tensor, base_noise: torch.Tensor) -> torch.Tensor:
        raise NotImplementedError

    def reset(self, worlds: torch.Tensor, num_worlds: int) -> None:
        """Episodes start in ``worlds`` (indices into a batch of ``num_worlds``): a policy with a
        memory forgets those worlds' state here. Stateless policies ignore it."""

    def describe(self) -> dict:
        return {
            "kind": self.kind,
            "noise": self.noise,
            "batch_invariant": self.batch_invariant,
            "path": self.path,
            "sha256": self.sha256,
            "observes_body": None if self.body_observation is None else list(self.body_observation),
        }

    def check_sizes(self, obs_dim: int, act_dim: int, robot: str) -> None:
        """ValueError naming both sizes if the policy does not fit the robot (one probe call if unknown)."""
        if self.obs_dim is None or self.act_dim is None:
            probe = torch.zeros(2, obs_dim)
            try:
                out = self.actions(probe, torch.zeros(2, act_dim))
            except Exception as e:
                raise ValueError(
                    f"the policy does not accept {robot}'s observation of {obs_dim} entries: "
                    f"{type(e).__name__}: {str(e)[:200]}"
                ) from None
            self.obs_dim, got = obs_dim, tuple(out.shape)
            if got != (2, act_dim):
                raise ValueError(
                    f"the policy maps {robot}'s observation of {obs_dim} entries to actions of shape {got[1:]}, "
                    f"but {robot} has {act_dim} actuators"
                )
            self.act_dim = act_dim
        if (self.obs_dim, self.act_dim) != (obs_dim, act_dim):
            raise ValueError(
                f"the policy takes observations of {self.obs_dim} entries and gives {self.act_dim} actions; "
                f"{robot} observes {obs_dim} entries and has {act_dim} actuators"
            )


class ActorAdapter(PolicyAdapter):
    """The project's own actor (``make_actor`` / ``load_policy``), computed row by row."""

    kind = "torchrl-abs"
    batch_invariant = True

    def __init__(self, actor, *, deterministic: bool = False):
        self.actor = actor
        self.params, self.dist_module = actor.module[0], actor.module[1]
        spec = getattr(actor, "policy_spec", None)
        self.robot = getattr(actor, "robot", None)
        self.obs_dim, self.act_dim = (spec.obs_dim, spec.act_dim) if spec is not None else (None, None)
        self.body_observation = getattr(spec, "body_observation", None)
        self.deterministic = bool(deterministic)
        self.noise = "none" if deterministic else "episode"
        self.path, self.sha256 = getattr(actor, "path", None), getattr(actor, "sha256", None)

    @torch.no_grad()
    def actions(self, observation, base_noise):
        """Every linear layer is an elementwise product summed over its inputs, row by row, so that
        an episode's actions do not depend on which other episodes share the batch or where in it
        they sit: GEMM and even batched GEMV kernels round differently with the batch size, which
        would make results depend on the number of worlds, the chunking, or the machines of a
        distributed run (about 0.5 ms per step for 700 worlds and a 64x64 network)."""
        loc, scale = _rowwise(self.params.module, observation)
        dist = self.dist_module.get_dist(TensorDict({"loc": loc, "scale": scale}, batch_size=loc.shape[:-1]))
        if self.deterministic:
            return dist.deterministic_sample
        x = loc + scale * base_noise
        for t in dist.transforms:
            x = t(x)
        return x


class TensorDictAdapter(PolicyAdapter):
    """Any TorchRL ``TensorDictModule`` reading ``"observation"`` and writing ``"action"``.

    A ``ProbabilisticActor`` with a (Tanh)Normal distribution gets its noise from the episode seed;
    other distributions sample with torch's generator (``noise == "own"``).
    """

    kind = "tensordict"

    def __init__(self, module, *, deterministic: bool = False):
        self.module = module
        self.deterministic = bool(deterministic)
        self.robot = getattr(module, "robot", None)
        self.path, self.sha256 = getattr(module, "path", None), getattr(module, "sha256", None)
        self._get_dist = getattr(module, "get_dist", None)
        self.noise = "none" if deterministic or self._get_dist is None else "episode"

    @torch.no_grad()
    def actions(self, observation, base_noise):
        td = TensorDict({"observation": observation}, batch_size=observation.shape[:1])
        if self._get_dist is None:
            return self.module(td)["action"]
        dist = self._get_dist(td)
        if self.deterministic:
            for name in ("deterministic_sample", "mode", "mean"):
                try:
                    value = getattr(dist, name, None)
                except (NotImplementedError, RuntimeError):
                    value = None
                if value is not None:
                    return value
            raise ValueError(f"the policy's {type(dist).__name__} has no deterministic action (mode or mean)")
        inner, loc, scale = dist, getattr(dist, "loc", None), getattr(dist, "scale", None)
        while (loc is None or scale is None) and hasattr(inner, "base_dist"):  # Independent(Normal), ...
            inner = inner.base_dist
            loc, scale = getattr(inner, "loc", None), getattr(inner, "scale", None)
        if loc is None or scale is None or loc.shape != base_noise.shape:
            self.noise = "own"  # a distribution whose Gaussian cannot be reached: it samples itself
            return dist.sample()
        x = loc + scale * base_noise
        for t in getattr(dist, "transforms", []):
            x = t(x)
        return x


class ModuleAdapter(PolicyAdapter):
    """A ``torch.nn.Module`` (or TorchScript module) ``observation (B, obs) -> action (B, act)``; deterministic."""

    kind = "module"

    def __init__(self, module: torch.nn.Module, *, obs_dtype: torch.dtype = torch.float32):
        self.module = module.eval() if hasattr(module, "eval") else module
        self.obs_dtype = obs_dtype

    @torch.no_grad()
    def actions(self, observation, base_noise):
        out = self.module(observation.to(self.obs_dtype))
        if isinstance(out, tuple | list):
            out = out[0]
        return torch.as_tensor(out).to(torch.float32)


class RecurrentModuleAdapter(PolicyAdapter):
    """A recurrent TorchScript policy that keeps its memory in buffers, as rsl_rl's exported LSTM / GRU
    policies do (legged_gym, ``unitree_rl_gym``'s ``motion.pt``): ``hidden_state`` (and, for an
    LSTM, ``cell_state``) of shape ``(layers, 1, hidden)``, updated by every call, and
    ``reset_memory()``.

    Each world keeps its own memory, zero at the start of its episodes; deterministic. Two ways to
    run it:

    * ``exact=False`` (default): one call per step for the whole batch, the buffers resized to
      ``(layers, B, hidden)``. About 40 times cheaper than world by world (a batch-1 call of a
      small TorchScript LSTM costs ~0.3-0.5 ms, as much as the H1's ten physics steps); like other
      foreign policies, an episode then depends on its batch up to float rounding.
    * ``exact=True``: one world at a time with that world's memory in the buffers, exactly as its
      authors run it (batch 1, and with autograd on, as upstream's deploy script calls it:
      TorchScript optimises a graph differently under ``no_grad``, which changes its float
      rounding by ~1e-6), so an episode does not depend on its batch (``batch_invariant``) and
      matches upstream's loop bit for bit (tests/test_h1.py).
    """

    kind = "torchscript-recurrent"

    def __init__(self, module: torch.nn.Module, *, exact: bool = False):
        self.module = module.eval()
        self.exact = bool(exact)
        self.batch_invariant = self.exact
        names = dict(module.named_buffers())
        self._keys = [k for k in ("hidden_state", "cell_state") if k in names]
        if "hidden_state" not in self._keys:
            raise ValueError("a recurrent policy keeps its memory in a 'hidden_state' buffer; this module has none")
        self._shapes = {k: tuple(names[k].shape) for k in self._keys}
        for k, shape in self._shapes.items():
            if len(shape) != 3 or shape[1] != 1:
                raise ValueError(f"the policy's {k} has shape {shape}, expected (layers, 1, hidden)")
        self._memory: dict[str, torch.Tensor] = {}

    def _ensure(self, num_worlds: int) -> None:
        if not self._memory or next(iter(self._memory.values())).shape[0] != num_worlds:
            self._memory = {k: torch.zeros(num_worlds, *s) for k, s in self._shapes.items()}

    def reset(self, worlds, num_worlds):
        self._ensure(int(num_worlds))
        for mem in self._memory.values():
            mem[torch.as_tensor(worlds, dtype=torch.long)] = 0.0

    def describe(self) -> dict:
        return {**super().describe(), "exact": self.exact}

    def actions(self, observation, base_noise):
        B = observation.shape[0]
        self._ensure(B)
        x = observation.detach().to(torch.float32)
        buffers = {k: getattr(self.module, k) for k in self._keys}
        saved = {k: b.clone() for k, b in buffers.items()}
        if not self.exact:
            try:
                with torch.no_grad():
                    for k in self._keys:  # (B, layers, 1, hidden) -> the module's (layers, B, hidden)
                        setattr(self.module, k, self._memory[k][:, :, 0].transpose(0, 1).contiguous())
                    out = self.module(x)
                    for k in self._keys:
                        self._memory[k][:, :, 0] = getattr(self.module, k).transpose(0, 1)
            finally:
                for k in self._keys:
                    setattr(self.module, k, saved[k])
            return out.to(torch.float32)
        rows = []
        try:
            for w in range(B):
                with torch.no_grad():
                    for k, b in buffers.items():
                        b.copy_(self._memory[k][w])
                with torch.enable_grad():
                    rows.append(self.module(x[w : w + 1]).detach())
                with torch.no_grad():
                    for k, b in buffers.items():
                        self._memory[k][w] = b
        finally:
            with torch.no_grad():
                for k, b in buffers.items():
                    b.copy_(saved[k])
        return torch.cat(rows).to(torch.float32)


class CallableAdapter(PolicyAdapter):
    """A plain Python callable on numpy arrays: ``fn(observation (B, obs)) -> action (B, act)``."""

    kind = "callable"

    def __init__(self, fn: Callable[[np.ndarray], np.ndarray]):
        self.fn = fn

    def actions(self, observation, base_noise):
        out = np.asarray(self.fn(observation.detach().cpu().numpy().astype(np.float64)), dtype=np.float32)
        return torch.as_tensor(out)


class SB3Adapter(PolicyAdapter):
    """A Stable-Baselines3 PPO, SAC or TD3 model, acting as SB3's ``predict`` does.

    Observations are normalised with the ``VecNormalize`` statistics when given (SB3's formula:
    ``clip((obs - mean) / sqrt(var + epsilon), -clip_obs, clip_obs)``). PPO: the Gaussian's mean
    (deterministic) or mean + std x the episode's noise, clipped to the action bounds; SAC:
    tanh of its squashed Gaussian, mapped to the bounds; TD3: its deterministic actor.

    ``time_feature`` (``{"max_steps": T, "test_mode": bool}``, an RL Zoo agent's
    ``TimeFeatureWrapper``): each world's observation gets ``1 - t / T`` appended before the
    normalisation, ``t`` the steps its episode has taken (1.0 throughout in test mode), in the
    model's observation dtype as sb3_contrib writes it; the robot's observation is then one entry
    shorter than the model's.
    """

    kind = "sb3"

    def __init__(
        self,
        model,
        *,
        normalize: dict | None = None,
        deterministic: bool = False,
        time_feature: dict | None = None,
    ):
        self.model, self.policy = model, model.policy
        self.algo = getattr(model, "algo_name", type(model).__name__)  # sb3_files.SafeSB3Model names it
        if self.algo not in ("PPO", "A2C", "SAC", "TD3", "DDPG"):
            raise ValueError(f"SB3 algorithm {self.algo} is not supported (PPO, A2C, SAC, TD3, DDPG)")
        if getattr(model, "use_sde", False) or getattr(self.policy, "use_sde", False):
            raise ValueError(
                "SB3 models trained with gSDE (use_sde=True) are not supported: their noise is state-dependent"
            )
        if self.algo in ("PPO", "A2C") and getattr(self.policy, "squash_output", False):
            raise ValueError("SB3 PPO/A2C policies with squash_output=True are not supported")
        self.policy.set_training_mode(False)  # as SB3's predict does
        space = model.action_space
        self.low = torch.as_tensor(space.low, dtype=torch.float32)
        self.high = torch.as_tensor(space.high, dtype=torch.float32)
        self.obs_dim, self.act_dim = int(np.prod(model.observation_space.shape)), int(np.prod(space.shape))
        self.normalize = normalize
        self.time_feature = None if time_feature is None else dict(time_feature)
        if self.time_feature is not None:
            self.obs_dim -= 1  # the feature is the model's last observation entry
        self._feature_dtype = torch.float64 if model.observation_space.dtype == np.float64 else torch.float32
        self._steps = torch.zeros(0, dtype=torch.long)  # steps taken in each world's episode
        self.zoo_env: str | None = None
        self.deterministic = bool(deterministic) or self.algo in ("TD3", "DDPG")
        self.noise = "none" if self.deterministic else "episode"

    def reset(self, worlds, num_worlds):
        self._ensure_steps(int(num_worlds))
        self._steps[torch.as_tensor(worlds, dtype=torch.long)] = 0

    def _ensure_steps(self, num_worlds: int) -> None:
        if len(self._steps) != num_worlds:
            self._steps = torch.zeros(num_worlds, dtype=torch.long)

    def describe(self) -> dict:
        info = super().describe()
        if self.time_feature is not None:
            info["wrappers"] = [{"TimeFeatureWrapper": dict(self.time_feature)}]
        if self.zoo_env is not None:
            info["zoo_env"] = self.zoo_env
        return info

    def _obs(self, observation: torch.Tensor) -> torch.Tensor:
        x = observation.to(torch.float64)
        if self.time_feature is not None:  # sb3_contrib: np.append(obs, np.array(1 - t / T, dtype))
            self._ensure_steps(len(x))
            T = self.time_feature["max_steps"]
            left = torch.ones(len(x), dtype=torch.float64)
            if not self.time_feature["test_mode"]:
                left = 1 - self._steps.to(torch.float64) / T
            x = torch.cat([x, left.to(self._feature_dtype).to(torch.float64).unsqueeze(1)], dim=1)
            self._steps = self._steps + 1
        n = self.normalize
        if n is not None:
            x = ((x - n["mean"]) / torch.sqrt(n["var"] + n["epsilon"])).clamp(-n["clip_obs"], n["clip_obs"])
        return x.to(torch.float32)

    @torch.no_grad()
    def actions(self, observation, base_noise):
        obs = self._obs(observation)
        if self.algo in ("PPO", "A2C"):
            gauss = self.policy.get_distribution(obs).distribution
            a = gauss.mean if self.deterministic else gauss.mean + gauss.stddev * base_noise
            return torch.maximum(torch.minimum(a, self.high), self.low)
        if self.algo == "SAC":
            mean, log_std, _ = self.policy.actor.get_action_dist_params(obs)
            u = mean if self.deterministic else mean + log_std.exp() * base_noise
            scaled = torch.tanh(u)
        else:  # TD3, DDPG: a deterministic actor in [-1, 1]
            scaled = self.policy.actor(obs)
        return self.low + 0.5 * (scaled + 1.0) * (self.high - self.low)


class _MeanAction(torch.nn.Module):
    """The deterministic action of a project actor as a plain module (for TorchScript export)."""

    def __init__(self, actor):
        super().__init__()
        self.body = actor.module[0].module  # normaliser -> Gaussian head
        probe = actor.get_dist(TensorDict({"observation": torch.zeros(1, actor.policy_spec.obs_dim)}, [1]))
        self._transforms = list(probe.transforms)

    def forward(self, observation: torch.Tensor) -> torch.Tensor:
        x, _ = self.body(observation)
        for t in self._transforms:  # tanh, then the affine map to the action bounds
            x = torch.tanh(x) if "Tanh" in type(t).__name__ else t(x)
        return x


def export_torchscript(actor, path: str) -> str:
    """Write the deterministic action of a project policy (``load_policy(...)``) as a TorchScript file.
    An adaptive policy (:mod:`torchrl_abs.policies.adaptive`) keeps its history inside the module."""
    if callable(getattr(actor, "torchscript_module", None)):
        module = actor.torchscript_module()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            scripted = torch.jit.script(module)
            buffer = io.BytesIO()
            torch.jit.save(scripted, buffer)
        return atomic_write(path, buffer.getvalue())
    module = _MeanAction(actor).eval()
    example = torch.zeros(1, actor.policy_spec.obs_dim)
    with torch.no_grad(), warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # TorchScript is what deployed policies ship as
        traced = torch.jit.trace(module, example, check_trace=False)
        buffer = io.BytesIO()
        torch.jit.save(traced, buffer)
    return atomic_write(path, buffer.getvalue())


def load_torchscript(path: str, *, exact: bool = False) -> ModuleAdapter:
    """A TorchScript file (``torch.jit.save``) as a deterministic policy; a recurrent one (rsl_rl's
    exported LSTM, with ``hidden_state`` buffers) as :class:`RecurrentModuleAdapter` (``exact``: run
    it world by world, bit-identical to its authors' batch-1 calls)."""
    if not os.path.isfile(path):
        raise ValueError(f"TorchScript policy not found: {path}")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            module = torch.jit.load(path, map_location="cpu")
    except Exception as e:
        raise ValueError(f"{path} is not a TorchScript file: {type(e).__name__}: {str(e)[:200]}") from None
    recurrent = "hidden_state" in dict(module.named_buffers())
    adapter = RecurrentModuleAdapter(module, exact=exact) if recurrent else ModuleAdapter(module)
    adapter.kind = "torchscript-recurrent" if recurrent else "torchscript"
    adapter.path, adapter.sha256 = path, file_digest(path)
    return adapter


def load_sb3(
    path: str, *, vecnormalize: str | None = None, deterministic: bool = False, trust: bool = False
) -> SB3Adapter:
    """A Stable-Baselines3 model file (``model.save``), with its ``VecNormalize`` statistics file.

    ``path`` may be an RL Zoo agent (:func:`~torchrl_abs.policies.zoo.find_zoo_agent`: its run
    folder, its ``<env>/`` folder, or a zip beside that folder): its ``vecnormalize.pkl`` is then
    read when its ``config.yml`` sets ``normalize`` (unless ``vecnormalize`` names another file)
    and its ``TimeFeatureWrapper`` applied; SB3 1.x files on ``gym`` spaces read as others.

    By default neither file runs code (:mod:`torchrl_abs.policies.sb3_files`: the policy is built from the
    model's description and its weights read with ``weights_only``; the statistics through an
    unpickler that admits numpy's arrays only). ``trust=True`` (``sb3:PATH?trust=1``) reads them
    with SB3's own loaders, which unpickle parts of the files: only for files you trust (a model
    whose policy this reader does not build, e.g. a custom network). Needs ``pip install
    "torchrl-abs[sb3]"``.
    """
    try:
        import stable_baselines3 as sb3  # noqa: PLC0415 (optional extra: only with trust=1)
    except ImportError:
        raise ValueError("sb3: policies need Stable-Baselines3: pip install -e '.[sb3]'") from None
    if not os.path.exists(path):
        raise ValueError(f"SB3 model not found: {path}")
    agent = find_zoo_agent(path)  # None: a plain SB3 zip
    if agent is not None:
        path = agent.model
        vecnormalize = vecnormalize or agent.vecnormalize
    if not os.path.isfile(path):
        raise ValueError(f"SB3 model not found: {path}")

    if not zipfile.is_zipfile(path):
        raise ValueError(f"{path} is not a Stable-Baselines3 model (.zip)")

    with zipfile.ZipFile(path) as z:
        try:
            data = json.loads(z.read("data").decode()) if "data" in z.namelist() else {}
        except ValueError:
            data = {}
    data = data if isinstance(data, dict) else {}
    module = (
        str((data.get("policy_class") or {}).get("__module__", ""))
        if isinstance(data.get("policy_class"), dict)
        else ""
    )
    algo = None
    if module.startswith("stable_baselines3.sac"):
        algo = "SAC"
    elif module.startswith("stable_baselines3.td3"):
        algo = "TD3"  # TD3's loader also reads DDPG files (DDPG is a TD3)
    elif module == "stable_baselines3.common.policies":
        algo = "PPO" if "clip_range" in data else "A2C"
    if algo is None:
        raise ValueError(f"{path}: cannot tell which SB3 algorithm saved it (PPO, SAC, TD3, A2C, DDPG)")
    if trust:
        try:
            model = getattr(sb3, algo).load(path, device="cpu")
        except Exception as e:  # SB3's loader: a truncated or foreign zip
            raise ValueError(
                f"{path}: Stable-Baselines3 cannot load it as {algo}: {type(e).__name__}: {str(e)[:200]}"
            ) from None
    else:
        model = read_sb3_model(path, algo, data)
    normalize = None
    files = [path]
    if vecnormalize:
        if not os.path.isfile(vecnormalize):
            raise ValueError(f"VecNormalize statistics not found: {vecnormalize}")

        stats = read_vecnormalize(vecnormalize, trust=trust)
        if stats is not None:
            obs_dim = int(np.prod(model.observation_space.shape))
            if stats["mean"].size != obs_dim:
                raise ValueError(
                    f"{vecnormalize}: statistics of {stats['mean'].size} observation entries, but the model "
                    f"{path} observes {obs_dim}: statistics of another model or robot"
                )
            normalize = {
                "mean": torch.as_tensor(stats["mean"], dtype=torch.float64).reshape(-1),
                "var": torch.as_tensor(stats["var"], dtype=torch.float64).reshape(-1),
                "epsilon": float(stats["epsilon"]),
                "clip_obs": float(stats["clip_obs"]),
            }
        files.append(vecnormalize)
    time_feature = None if agent is None else agent.time_feature
    if time_feature is not None and len(model.observation_space.shape) != 1:
        raise ValueError(
            f"{path}: TimeFeatureWrapper needs a flat observation, the model's is {model.observation_space}"
        )
    if agent is not None and agent.config is not None:
        files.append(agent.config)  # its wrappers are part of the policy
    adapter = SB3Adapter(model, normalize=normalize, deterministic=deterministic, time_feature=time_feature)
    adapter.zoo_env = None if agent is None else agent.env
    adapter.path, adapter.sha256 = path, file_digest(*files)
    return adapter


def as_policy(policy, *, deterministic: bool = False) -> PolicyAdapter:
    """Wrap ``policy`` (any of the kinds of the module docstring) in its adapter."""

    if isinstance(policy, PolicyAdapter):
        return policy
    if callable(getattr(policy, "as_adapter", None)):  # a policy that brings its own (adaptive.py)
        return policy.as_adapter(deterministic=deterministic)
    if _is_project_actor(policy):
        return ActorAdapter(policy, deterministic=deterministic)
    if isinstance(policy, TensorDictModuleBase):
        return TensorDictAdapter(policy, deterministic=deterministic)
    if isinstance(policy, torch.nn.Module | torch.jit.ScriptModule):
        if "hidden_state" in dict(policy.named_buffers()):
            return RecurrentModuleAdapter(policy)
        return ModuleAdapter(policy)
    if hasattr(policy, "policy") and hasattr(policy, "predict") and hasattr(policy, "action_space"):
        return SB3Adapter(policy, deterministic=deterministic)
    if callable(policy):
        return CallableAdapter(policy)
    raise ValueError(
        f"policy must be a policy file or name, a TensorDictModule, an nn.Module, an SB3 model or a callable, "
        f"got {type(policy).__name__}"
    )


def _is_project_actor(policy) -> bool:
    module = getattr(policy, "module", None)
    try:
        return isinstance(module[0].module[1], GaussianHead)
    except (TypeError, IndexError, AttributeError, KeyError):
        return False


#: floats of the (rows, out, in) products a linear layer forms at once (1 MiB: stays in cache)
_ROWWISE_FLOATS = 2**18


def _rowwise(module: torch.nn.Module, x: torch.Tensor):
    """Forward ``module`` with every ``nn.Linear`` as a per-row product-and-sum (batch-invariant)."""
    if isinstance(module, torch.nn.Linear):
        return _rowwise_linear(module, x)
    if isinstance(module, torch.nn.Sequential):
        for m in module:
            x = _rowwise(m, x)
        return x
    if hasattr(module, "net") and hasattr(module, "log_std"):  # the policy's Gaussian head
        loc = _rowwise(module.net, x)
        return loc, module.log_std.clamp(*LOG_STD_RANGE).exp().expand_as(loc)
    children = list(module.children())
    if not children:  # elementwise layers: activations, the observation normaliser
        return module(x)
    raise TypeError(f"cannot evaluate {type(module).__name__} row by row")


def _rowwise_linear(layer: torch.nn.Linear, x: torch.Tensor) -> torch.Tensor:
    """``layer(x)`` as each row's products with the weights, summed over the inputs.

    A row's sum runs over its own products in the same order whatever the other rows are, so an
    episode's actions do not depend on the batch it runs in (a matrix product's blocking does).
    The rows go a few at a time: the (rows, out, in) products then stay in cache instead of being
    a fresh allocation of tens of MB per step (the Humanoid's first layer: 356 KB per row); the
    values are the same bits as all rows at once.
    """
    W = layer.weight
    rows = max(1, _ROWWISE_FLOATS // W.numel())
    lead, n = x.shape[:-1], x[..., 0].numel()
    flat = x.reshape(n, x.shape[-1])
    if n <= rows:
        y = (flat.unsqueeze(-2) * W).sum(-1)
    else:
        y = torch.empty((n, W.shape[0]), dtype=torch.result_type(flat, W))
        for start in range(0, n, rows):
            y[start : start + rows] = (flat[start : start + rows].unsqueeze(-2) * W).sum(-1)
    y = y.reshape(*lead, W.shape[0])
    return y + layer.bias if layer.bias is not None else y
