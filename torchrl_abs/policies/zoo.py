"""RL Zoo agents (rl-baselines3-zoo, its rl-trained-agents): the model, its VecNormalize statistics and
the observation wrappers of its ``config.yml``, read without running code from any of them.

The zoo saves a run as::

    <algo>/<env>_<id>/<env>.zip                the model (also best_model.zip, rl_model_*_steps.zip)
    <algo>/<env>_<id>/<env>/config.yml         its hyperparameters: env_wrapper, normalize, ...
    <algo>/<env>_<id>/<env>/args.yml           the training command line: env, algo, seed, ...
    <algo>/<env>_<id>/<env>/vecnormalize.pkl   the VecNormalize statistics, when normalize is set

:func:`find_zoo_agent` takes the run folder, its ``<env>`` folder or a zip beside one and finds the
rest as the zoo's ``enjoy.py`` does. The YAML files are read with yaml's safe loader plus the one
Python tag the zoo writes (``!!python/object/apply:collections.OrderedDict``, a list of pairs, read
as a dict); any other tag is refused. ``normalize`` (``true``, a dict, or a dict's text) says
whether ``vecnormalize.pkl`` is needed; ``env_wrapper`` names the wrappers: those that change the
observation the policy sees must be applied by the loader, and :data:`SUPPORTED_WRAPPERS` are
(sb3_contrib's ``TimeFeatureWrapper``, also under the zoo's older names); any other is refused by
name, as are ``frame_stack`` and ``vec_env_wrapper``.
"""

from __future__ import annotations

import ast
import os
import re
from dataclasses import dataclass

import yaml

__all__ = ["SUPPORTED_WRAPPERS", "ZooAgent", "find_zoo_agent", "is_zoo_folder", "read_zoo_yaml"]

#: the names a zoo config gives the wrappers this loader applies (what each does: :class:`ZooAgent`)
SUPPORTED_WRAPPERS = {
    "sb3_contrib.common.wrappers.TimeFeatureWrapper": "TimeFeatureWrapper",
    "sb3_contrib.common.wrappers.time_feature.TimeFeatureWrapper": "TimeFeatureWrapper",
    "rl_zoo3.wrappers.TimeFeatureWrapper": "TimeFeatureWrapper",
    "utils.wrappers.TimeFeatureWrapper": "TimeFeatureWrapper",  # the zoo before sb3_contrib
}
#: TimeFeatureWrapper's keyword arguments and defaults (sb3_contrib/common/wrappers/time_feature.py)
TIME_FEATURE_DEFAULTS = {"max_steps": 1000, "test_mode": False}
#: config.yml entries that would wrap the vectorised env in a way this loader does not reproduce
_UNSUPPORTED_KEYS = ("frame_stack", "vec_env_wrapper")


@dataclass(frozen=True)
class ZooAgent:
    """The files of a zoo agent and what its ``config.yml`` asks of the loader.

    Attributes:
        model: the model zip.
        stats: the folder of ``config.yml`` / ``args.yml`` / ``vecnormalize.pkl``.
        config: the ``config.yml`` path (None where the folder has none).
        env: the env id the agent was trained on (``args.yml``), e.g. ``"Walker2d-v3"``.
        vecnormalize: the statistics file, when ``normalize`` asks for observation statistics.
        time_feature: TimeFeatureWrapper's ``max_steps`` and ``test_mode`` when it wraps the env:
            the observation gets ``1 - t / max_steps`` appended (``t``: steps taken in the episode;
            1.0 throughout in test mode), as sb3_contrib computes it, before VecNormalize.
    """

    model: str
    stats: str
    config: str | None
    env: str | None
    vecnormalize: str | None
    time_feature: dict | None


class _ZooLoader(yaml.SafeLoader):
    """yaml's safe loader, with the zoo's ``OrderedDict`` tag read as a plain dict."""


def _ordered_dict(loader: yaml.SafeLoader, node: yaml.Node) -> dict:
    args = loader.construct_sequence(node, deep=True)
    pairs = args[0] if len(args) == 1 else None
    if not isinstance(pairs, list) or not all(
        isinstance(p, list) and len(p) == 2 and isinstance(p[0], str | int | float | bool) for p in pairs
    ):
        raise yaml.constructor.ConstructorError(
            None, None, "an OrderedDict that is not a list of pairs", node.start_mark
        )
    return {k: v for k, v in pairs}


_ZooLoader.add_constructor("tag:yaml.org,2002:python/object/apply:collections.OrderedDict", _ordered_dict)


def read_zoo_yaml(path: str) -> dict:
    """A zoo ``config.yml`` / ``args.yml`` as a dict (ValueError naming the file otherwise)."""
    try:
        with open(path, encoding="utf-8") as f:
            data = yaml.load(f, Loader=_ZooLoader)  # a SafeLoader subclass: one tag added, nothing unsafe
    except yaml.YAMLError as e:
        problem = str(getattr(e, "problem", None) or e).splitlines()[0]
        raise ValueError(f"{path} is not a zoo config this loader reads safely: {problem}") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ValueError(f"{path} is not a zoo config (a mapping of names to values), got {type(data).__name__}")
    return data


def _model_of_run(folder: str) -> str | None:
    """The final model of a zoo run folder: ``<env>.zip`` beside its ``<env>/`` folder."""
    found = [
        os.path.join(folder, name + ".zip")
        for name in sorted(os.listdir(folder))
        if os.path.isfile(os.path.join(folder, name + ".zip")) and _is_stats(os.path.join(folder, name))
    ]
    return found[0] if len(found) == 1 else None


def _is_stats(folder: str) -> bool:
    return os.path.isdir(folder) and any(
        os.path.isfile(os.path.join(folder, f)) for f in ("config.yml", "args.yml", "vecnormalize.pkl")
    )


def is_zoo_folder(path: str) -> bool:
    """``path`` is a zoo run folder (``<env>.zip`` beside ``<env>/``) or the ``<env>/`` folder of one."""
    if not os.path.isdir(path):
        return False
    if _model_of_run(path) is not None:
        return True
    return _is_stats(path) and os.path.isfile(os.path.normpath(path) + ".zip")


def _stats_of_zip(path: str) -> str | None:
    """The zoo folder of a model zip: ``<stem>/`` beside it; for the zoo's other checkpoints of a run
    (``best_model.zip``, ``rl_model_<n>_steps.zip``), the one ``<env>/`` folder beside them that holds
    a ``config.yml`` (a folder of statistics alone is no evidence that they belong to this model)."""
    folder, stem = os.path.split(os.path.abspath(path))
    name = os.path.splitext(stem)[0]
    own = os.path.join(folder, name)
    if _is_stats(own):
        return own
    if name != "best_model" and not re.fullmatch(r"rl_model_\d+_steps", name):
        return None
    others = [
        os.path.join(folder, n)
        for n in sorted(os.listdir(folder))
        if os.path.isfile(os.path.join(folder, n, "config.yml"))
    ]
    return others[0] if len(others) == 1 else None


def _kwargs_text(text: str, path: str, key: str) -> dict:
    """A dict written as Python text (``"{'norm_obs': True}"`` or ``"dict(norm_obs=True)"``), read
    as literals only (the zoo ``eval``s it)."""
    try:
        tree = ast.parse(text.strip(), mode="eval").body
        if isinstance(tree, ast.Call) and isinstance(tree.func, ast.Name) and tree.func.id == "dict" and not tree.args:
            return {kw.arg: ast.literal_eval(kw.value) for kw in tree.keywords if kw.arg is not None}
        value = ast.literal_eval(tree)
    except (ValueError, SyntaxError):
        value = None
    if not isinstance(value, dict):
        raise ValueError(f"{path}: {key} {text[:80]!r} is not a dict of plain values")
    return value


def _normalizes_observations(config: dict, path: str) -> bool:
    value = config.get("normalize", False)
    if isinstance(value, str):
        value = _kwargs_text(value, path, "normalize")
    if isinstance(value, dict):
        return bool(value.get("norm_obs", True))
    return bool(value)


def _time_feature(config: dict, path: str) -> dict | None:
    """The TimeFeatureWrapper of ``env_wrapper`` (None without one); ValueError naming any other."""
    for key in _UNSUPPORTED_KEYS:
        value = config.get(key)
        if value and not (key == "frame_stack" and value == 1):  # one frame is no stacking
            raise ValueError(
                f"{path}: {key}={config[key]!r} is not supported by this loader (it reproduces "
                f"env_wrapper {sorted(set(SUPPORTED_WRAPPERS.values()))} and VecNormalize only)"
            )
    wrappers = config.get("env_wrapper")
    if wrappers is None:
        return None
    found = None
    for item in wrappers if isinstance(wrappers, list) else [wrappers]:
        if isinstance(item, dict) and len(item) == 1:
            name, kwargs = next(iter(item.items()))
        else:
            name, kwargs = item, {}
        kwargs = kwargs or {}
        if not isinstance(name, str) or name not in SUPPORTED_WRAPPERS:
            raise ValueError(f"{path}: env_wrapper {name!r} is not supported; supported: {sorted(SUPPORTED_WRAPPERS)}")
        if not isinstance(kwargs, dict) or set(kwargs) - set(TIME_FEATURE_DEFAULTS):
            raise ValueError(f"{path}: {name} arguments {kwargs!r} are not among {sorted(TIME_FEATURE_DEFAULTS)}")
        if found is not None:
            raise ValueError(f"{path}: env_wrapper names TimeFeatureWrapper twice")
        found = {**TIME_FEATURE_DEFAULTS, **kwargs}
        if isinstance(found["max_steps"], bool) or not isinstance(found["max_steps"], int) or found["max_steps"] < 1:
            raise ValueError(f"{path}: TimeFeatureWrapper max_steps must be an int >= 1, got {found['max_steps']!r}")
        found["test_mode"] = bool(found["test_mode"])
    return found


def find_zoo_agent(path: str) -> ZooAgent | None:
    """The zoo agent at ``path``: a run folder, its ``<env>/`` folder, or a model zip beside such a
    folder. None for a zip with no zoo folder beside it (a plain SB3 model file); ValueError for a
    folder that holds no zoo agent, and for a config this loader cannot reproduce."""
    path = os.fspath(path)
    if os.path.isdir(path):
        model = _model_of_run(path)
        if model is None and _is_stats(path) and os.path.isfile(os.path.normpath(path) + ".zip"):
            model = os.path.normpath(path) + ".zip"
        if model is None:
            raise ValueError(
                f"{path} is not an RL Zoo agent folder (<env>.zip beside an <env>/ folder with config.yml, "
                "or that <env>/ folder)"
            )
    else:
        model = path
    stats = _stats_of_zip(model)
    if stats is None:
        return None
    config_path = os.path.join(stats, "config.yml")
    config = read_zoo_yaml(config_path) if os.path.isfile(config_path) else {}
    args_path = os.path.join(stats, "args.yml")
    args = read_zoo_yaml(args_path) if os.path.isfile(args_path) else {}
    vecnormalize = None
    if _normalizes_observations(config, config_path):
        vecnormalize = os.path.join(stats, "vecnormalize.pkl")
        if not os.path.isfile(vecnormalize):
            raise ValueError(f"{config_path} sets normalize, but {vecnormalize} is not there")
    elif not os.path.isfile(config_path) and os.path.isfile(os.path.join(stats, "vecnormalize.pkl")):
        vecnormalize = os.path.join(stats, "vecnormalize.pkl")  # no config: the statistics say what they hold
    env = args.get("env")
    return ZooAgent(
        model=model,
        stats=stats,
        config=config_path if os.path.isfile(config_path) else None,
        env=str(env) if env is not None else None,
        vecnormalize=vecnormalize,
        time_feature=_time_feature(config, config_path),
    )
