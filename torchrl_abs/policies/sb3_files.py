"""Stable-Baselines3 files read without running code from them.

SB3's own loaders unpickle: ``model.save``'s zip keeps the spaces, the policy's keyword arguments
and the schedules as cloudpickle blobs inside its ``data`` entry, and ``VecNormalize.save`` is a
pickle. A crafted file runs any code it likes when SB3 loads it. This module reads what a policy
needs and nothing else:

- the model: the algorithm's policy class from the readable fields of ``data`` (SB3 writes a
  plain-text description beside every blob: shapes, bounds, ``net_arch``, the activation's
  class path), built with SB3's own class, and its weights through
  ``torch.load(weights_only=True)``;
- the VecNormalize statistics: through an unpickler that admits only numpy's array and random
  state constructors and records SB3's own objects as plain attributes, without their code.

Files of SB3 1.x (the RL Zoo's agents) describe their spaces as ``gym.spaces.box.Box``: read
from the same plain-text fields (``dtype``, ``shape`` (gym 0.19) or ``_shape`` (gym 0.21+,
Gymnasium), ``low``, ``high``), so neither the pickle nor the ``gym`` module is needed; their
VecNormalize pickles name ``gym``'s Box too, kept as a record like Gymnasium's. SB3 1.x's
``net_arch=[dict(pi=..., vf=...)]`` is read as SB3 2.x's ``dict(pi=..., vf=...)``.

A file that cannot be read this way is refused with a message that names what stood in the
way; ``sb3:PATH?trust=1`` asks for SB3's own loader instead (only for files you trust).
"""

from __future__ import annotations

import ast
import importlib
import io
import json
import pickle
import zipfile

import gymnasium
import numpy as np
import torch

__all__ = ["SafeSB3Model", "read_sb3_model", "read_vecnormalize"]

#: the policy classes this reader builds, by the name in their description, and the algorithm
POLICY_CLASSES = {
    "ActorCriticPolicy": ("stable_baselines3.common.policies", "ActorCriticPolicy"),
    "SACPolicy": ("stable_baselines3.sac.policies", "SACPolicy"),
    "TD3Policy": ("stable_baselines3.td3.policies", "TD3Policy"),
}
#: activation functions a policy may name (torch.nn classes)
ACTIVATIONS = ("ReLU", "Tanh", "ELU", "LeakyReLU", "GELU", "SiLU", "Sigmoid", "Softplus", "Mish")
#: policy keyword arguments read from their text, and how
_LITERAL_KWARGS = (
    "net_arch",
    "log_std_init",
    "ortho_init",
    "squash_output",
    "use_expln",
    "share_features_extractor",
    "normalize_images",
    "full_std",
    "use_sde",
    "n_critics",
    "clip_mean",
)
_IGNORED_KWARGS = ("optimizer_class", "optimizer_kwargs")  # training only
_FLATTEN = "<class 'stable_baselines3.common.torch_layers.FlattenExtractor'>"
#: the Box classes whose readable fields this reader takes (Gymnasium's; gym's in SB3 1.x files)
BOX_TYPES = ("<class 'gymnasium.spaces.box.Box'>", "<class 'gym.spaces.box.Box'>")
TRUST_HINT = "or, for a file you trust, load it with SB3's own loader: sb3:PATH?trust=1"


class SafeSB3Model:
    """What :class:`~torchrl_abs.policies.adapters.SB3Adapter` reads of an SB3 model: the algorithm, its
    policy (an SB3 policy module with the file's weights) and spaces."""

    def __init__(self, algo: str, policy, observation_space, action_space, use_sde: bool):
        self.algo_name, self.policy, self.use_sde = algo, policy, use_sde
        self.observation_space, self.action_space = observation_space, action_space


def _array(text, dtype: str, path: str, what: str) -> np.ndarray:
    if isinstance(text, list):
        text = " ".join(map(str, np.asarray(text, dtype=object).reshape(-1)))
    if not isinstance(text, str) or "..." in text:
        raise ValueError(f"{path}: the {what} of its space is not written out in full; {TRUST_HINT}")
    try:
        return np.array([float(x) for x in text.replace("[", " ").replace("]", " ").split()], dtype=dtype)
    except ValueError:
        raise ValueError(f"{path}: cannot read the {what} of its space ({text[:60]!r}); {TRUST_HINT}") from None


def _bound(entry: dict, key: str, dtype: str, shape: tuple, path: str, what: str) -> np.ndarray:
    """A Box bound from its text; Gymnasium's ``low_repr`` (one number for an even bound) where
    numpy's text of the array is cut short with "..."."""
    text, short = entry.get(key), entry.get(f"{key}_repr")
    if isinstance(text, str) and "..." in text and isinstance(short, str) and "..." not in short:
        value = _array(short, dtype, path, what)
        if value.size == 1:
            return np.full(shape, value[0], dtype=dtype)
    return _array(text, dtype, path, what)


def _box(entry, path: str, name: str):
    if not isinstance(entry, dict) or entry.get(":type:") not in BOX_TYPES:
        kind = entry.get(":type:") if isinstance(entry, dict) else type(entry).__name__
        raise ValueError(f"{path}: {name} is {kind}, not a Box (gymnasium's or gym's); {TRUST_HINT}")
    dtype = entry.get("dtype")
    if dtype not in ("float32", "float64"):
        raise ValueError(f"{path}: {name} has dtype {dtype!r}; {TRUST_HINT}")
    raw = entry.get("_shape", entry.get("shape"))  # gym 0.19 wrote "shape", gym 0.21+ and Gymnasium "_shape"
    try:
        shape = tuple(int(n) for n in (json.loads(raw) if isinstance(raw, str) else raw))
    except (TypeError, ValueError):
        raise ValueError(f"{path}: the shape of {name} is not described ({raw!r}); {TRUST_HINT}") from None
    low = _bound(entry, "low", dtype, shape, path, "low bound")
    high = _bound(entry, "high", dtype, shape, path, "high bound")
    if low.size != int(np.prod(shape)) or high.size != low.size:
        raise ValueError(f"{path}: the bounds of {name} do not have its shape {shape}; {TRUST_HINT}")
    return gymnasium.spaces.Box(low.reshape(shape), high.reshape(shape), shape=shape, dtype=dtype)


def _policy_kwargs(entry, path: str) -> dict:
    if entry is None:
        return {}
    if not isinstance(entry, dict):
        raise ValueError(f"{path}: policy_kwargs is not described; {TRUST_HINT}")
    out = {}
    for key, text in entry.items():
        if key.startswith(":"):  # ":type:", ":serialized:" (the blob, never read)
            continue
        if key in _IGNORED_KWARGS:
            continue
        if key == "activation_fn":
            name = str(text).rsplit(".", 1)[-1].rstrip("'>")
            if not str(text).startswith("<class 'torch.nn.modules.activation.") or name not in ACTIVATIONS:
                raise ValueError(f"{path}: activation_fn {text} is not one of torch.nn's {list(ACTIVATIONS)}")
            out[key] = getattr(torch.nn, name)
        elif key == "features_extractor_class":
            if text != _FLATTEN:
                raise ValueError(f"{path}: features_extractor_class {text} is not FlattenExtractor; {TRUST_HINT}")
        elif key in _LITERAL_KWARGS:
            try:
                out[key] = ast.literal_eval(str(text)) if isinstance(text, str) else text
            except (ValueError, SyntaxError):
                raise ValueError(f"{path}: policy_kwargs {key}={str(text)[:60]!r} is not a plain value") from None
            if key == "net_arch":
                out[key] = _net_arch(out[key], path)
        else:
            raise ValueError(f"{path}: policy_kwargs {key!r} is not read by this loader; {TRUST_HINT}")
    return out


def _net_arch(arch, path: str):
    """SB3 1.x's ``[dict(pi=..., vf=...)]`` as SB3 2.x's ``dict(pi=..., vf=...)``; layers shared by
    the policy and the value function (1.x's ``[64, dict(...)]``) no longer exist in SB3 2.x."""
    if isinstance(arch, list) and any(isinstance(a, dict) for a in arch):
        if len(arch) == 1:
            return arch[0]
        raise ValueError(
            f"{path}: net_arch {arch} has layers shared by the policy and the value function (SB3 1.x), "
            "which SB3 2.x does not build"
        )
    return arch


def read_sb3_model(path: str, algo: str, data: dict) -> SafeSB3Model:
    """The SB3 model of ``path`` (a ``model.save`` zip whose ``data`` is ``data``), its policy
    built from the description and loaded with ``weights_only`` (ValueError naming the problem)."""

    policy_class = data.get("policy_class") or {}
    init = str(policy_class.get("__init__", "")) if isinstance(policy_class, dict) else ""
    name = init.removeprefix("<function ").split(".", 1)[0] if init.startswith("<function ") else ""
    if name not in POLICY_CLASSES:
        raise ValueError(f"{path}: policy class {name or '(undescribed)'} is not one of {list(POLICY_CLASSES)}")
    module, cls = POLICY_CLASSES[name]
    policy_cls = getattr(importlib.import_module(module), cls)
    obs_space = _box(data.get("observation_space"), path, "observation_space")
    act_space = _box(data.get("action_space"), path, "action_space")
    kwargs = _policy_kwargs(data.get("policy_kwargs"), path)
    use_sde = bool(data.get("use_sde", False))
    if use_sde and name == "ActorCriticPolicy":
        kwargs["use_sde"] = True
    try:
        policy = policy_cls(obs_space, act_space, lambda _: 0.0, **kwargs)
    except TypeError as e:
        raise ValueError(f"{path}: SB3's {cls} does not take the file's policy_kwargs ({e})") from None
    with zipfile.ZipFile(path) as z:
        if "policy.pth" not in z.namelist():
            raise ValueError(f"{path} has no policy.pth (not a model.save zip)")
        raw = z.read("policy.pth")
    try:
        state = torch.load(io.BytesIO(raw), map_location="cpu", weights_only=True)
        policy.load_state_dict(state)
    except Exception as e:  # weights_only refusing an object, or weights of another network
        raise ValueError(f"{path}: its policy.pth does not load as {cls} weights ({type(e).__name__}: {e})") from None
    policy.set_training_mode(False)
    return SafeSB3Model(algo, policy, obs_space, act_space, use_sde)


class _Record:
    """An object of the pickle, kept as plain attributes (its class's code is never run)."""

    def __init__(self, *args, **kwargs):
        self._args = args

    def __setstate__(self, state):
        if isinstance(state, dict):
            self.__dict__.update(state)
        else:
            self._state = state


def _record(*args, **kwargs):
    return _Record(*args, **kwargs)


class _StatisticsUnpickler(pickle.Unpickler):
    """numpy's constructors of arrays, dtypes and random states; SB3's, Gymnasium's and gym's
    objects as records; anything else refused."""

    NUMPY = frozenset(
        {
            ("numpy._core.multiarray", "_reconstruct"),
            ("numpy.core.multiarray", "_reconstruct"),
            ("numpy._core.multiarray", "scalar"),
            ("numpy.core.multiarray", "scalar"),
            ("numpy", "ndarray"),
            ("numpy", "dtype"),
        }
    )
    RECORDS = frozenset(
        {
            ("stable_baselines3.common.vec_env.vec_normalize", "VecNormalize"),
            ("stable_baselines3.common.running_mean_std", "RunningMeanStd"),
            ("gymnasium.spaces.box", "Box"),
            ("gymnasium.spaces.dict", "Dict"),
            ("gym.spaces.box", "Box"),  # SB3 1.x (the RL Zoo's agents): kept as records, gym never imported
            ("gym.spaces.dict", "Dict"),
            ("numpy.random._mt19937", "MT19937"),
            ("numpy.random._pickle", "__generator_ctor"),
            ("numpy.random._pickle", "__bit_generator_ctor"),
            ("numpy.random._pickle", "__randomstate_ctor"),
            ("numpy.random._pcg64", "PCG64"),
            ("numpy.random.bit_generator", "__pyx_unpickle_SeedSequence"),
            ("numpy.random.bit_generator", "SeedSequence"),
            ("collections", "OrderedDict"),
        }
    )

    def find_class(self, module, name):
        if (module, name) in self.NUMPY:
            return super().find_class(module, name)
        if (module, name) in self.RECORDS:
            return _Record if name[0].isupper() and name != "OrderedDict" else _record
        raise pickle.UnpicklingError(f"refuses {module}.{name}")


def read_vecnormalize(path: str, *, trust: bool = False) -> dict | None:
    """The observation statistics of a ``VecNormalize.save`` file (``mean``, ``var``, ``epsilon``,
    ``clip_obs``), None when it does not normalise observations; ValueError naming the file and
    what it holds otherwise. ``trust``: unpickled as SB3 does, which runs whatever the file says
    (``sb3:...?trust=1``, for files you trust)."""
    try:
        with open(path, "rb") as f:
            vn = pickle.load(f) if trust else _StatisticsUnpickler(f).load()
        rms = vn.obs_rms
        mean = np.asarray(rms.mean, dtype=np.float64)
        var = np.asarray(rms.var, dtype=np.float64)
        epsilon, clip_obs, norm_obs = float(vn.epsilon), float(vn.clip_obs), bool(vn.norm_obs)
    except pickle.UnpicklingError as e:
        raise ValueError(
            f"{path} is not SB3 VecNormalize statistics as this loader reads them (the unpickler {e}); {TRUST_HINT}"
        ) from None
    except Exception as e:
        raise ValueError(
            f"{path} is not SB3 VecNormalize statistics (VecNormalize.save): {type(e).__name__}: {e}"
        ) from None
    if not norm_obs:
        return None
    if mean.shape != var.shape or not np.isfinite(mean).all() or not (np.isfinite(var).all() and (var >= 0).all()):
        raise ValueError(f"{path}: its observation statistics are not finite means and variances of one shape")
    return {"mean": mean, "var": var, "epsilon": epsilon, "clip_obs": clip_obs}
