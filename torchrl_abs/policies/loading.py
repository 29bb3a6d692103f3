"""One loader for every policy: a shipped name, a project policy file, ``torchscript:PATH``,
``sb3:PATH[?vecnormalize=FILE][&trust=1]`` or ``onnx:PATH[?output=NAME][&batch=rows][&threads=N]``
(files are also recognised by their content, and an RL Zoo agent folder as an SB3 policy)."""

from __future__ import annotations

import os
import zipfile

from torchrl.modules import ProbabilisticActor

from torchrl_abs.choices import POLICY_PREFIXES
from torchrl_abs.morphology import body_model
from torchrl_abs.policies.actor import load_actor, load_policy_file, shipped_policies
from torchrl_abs.policies.adapters import load_sb3, load_torchscript
from torchrl_abs.policies.adaptive import load_adaptive
from torchrl_abs.policies.onnx_policy import ONNX_OPTIONS, load_onnx, looks_like_onnx
from torchrl_abs.policies.zoo import is_zoo_folder
from torchrl_abs.robots import get_task

__all__ = ["POLICY_PREFIXES", "canonical_policy_name", "load_policy", "parse_policy_name"]


def parse_policy_name(name: str) -> tuple[str, str, dict[str, str]]:
    """``(kind, path, options)`` of a policy name: ``torchscript:PATH``, ``sb3:PATH[?vecnormalize=FILE][&trust=1]``,
    ``onnx:PATH[?output=NAME][&batch=auto|rows][&threads=N]``, or a project policy file / shipped name
    (kind ``"torchrl-abs"``). Files are also recognised by their content: an SB3 zip (``policy.pth``
    inside), a TorchScript archive (``constants.pkl``), an ONNX model (``.onnx``, or a file that
    starts as one), and an RL Zoo agent folder (``<env>.zip`` beside ``<env>/``, or that ``<env>/``
    folder) as SB3."""
    name = os.fspath(name)
    for prefix in POLICY_PREFIXES:
        if name.startswith(prefix + ":"):
            rest = name[len(prefix) + 1 :]
            path, _, query = rest.partition("?")
            options = dict(item.split("=", 1) for item in query.split("&") if "=" in item)
            allowed = {"sb3": {"vecnormalize", "trust"}, "onnx": set(ONNX_OPTIONS)}.get(prefix, set())
            unknown = sorted(set(options) - allowed)
            if unknown:
                raise ValueError(
                    f"policy {name!r}: unknown option(s) {unknown} (the options of {prefix}: {sorted(allowed)})"
                )
            return prefix, path, options
    if is_zoo_folder(name):
        return "sb3", name, {}
    if os.path.isfile(name):
        if zipfile.is_zipfile(name):
            with zipfile.ZipFile(name) as z:
                entries = z.namelist()
            if "policy.pth" in entries:
                return "sb3", name, {}
            if any("/code/" in e for e in entries) or any(e.endswith("/constants.pkl") for e in entries):
                return "torchscript", name, {}
        elif looks_like_onnx(name):
            return "onnx", name, {}
    elif name.lower().endswith(".onnx"):
        return "onnx", name, {}  # a missing .onnx file: said as an ONNX policy not found
    return "torchrl-abs", name, {}


def canonical_policy_name(name: str) -> str:
    """The name with its file path made absolute (a shipped name stays a name)."""
    kind, path, options = parse_policy_name(name)
    if kind == "torchrl-abs":
        return name if name in shipped_policies() else os.path.abspath(path)
    query = "&".join(f"{k}={os.path.abspath(v) if k == 'vecnormalize' else v}" for k, v in sorted(options.items()))
    return f"{kind}:{os.path.abspath(path)}" + (f"?{query}" if query else "")


def _load_foreign(kind: str, path: str, options: dict, *, robot: str | None, deterministic: bool):
    """A TorchScript, SB3 or ONNX policy as an adapter, its sizes checked against ``robot`` when given."""
    if kind == "torchscript":
        adapter = load_torchscript(path)
    elif kind == "onnx":
        threads = options.get("threads", "1")
        if not threads.isdigit() or int(threads) < 1:
            raise ValueError(f"policy onnx:{path}: threads must be an integer >= 1, got {threads!r}")
        adapter = load_onnx(
            path, output=options.get("output"), batch=options.get("batch", "auto"), threads=int(threads)
        )
    else:
        trust = options.get("trust", "0")
        if trust not in ("0", "1"):
            raise ValueError(f"policy sb3:{path}: trust must be 0 or 1, got {trust!r}")
        adapter = load_sb3(
            path, vecnormalize=options.get("vecnormalize"), deterministic=deterministic, trust=trust == "1"
        )
    adapter.robot = robot
    if robot is not None and getattr(adapter, "time_feature", None) is not None:
        # TimeFeatureWrapper counts down over its env's TimeLimit (env.spec.max_episode_steps) before
        # its own max_steps argument: the robot's episode length here
        adapter.time_feature["max_steps"] = int(get_task(robot).max_episode_steps)
    if robot is not None:
        model = body_model(robot).model
        adapter.check_sizes(get_task(robot).obs_dim(model.nq, model.nv, model.nbody), model.nu, robot)
    return adapter


def load_policy(
    name_or_path: str | os.PathLike, *, deterministic: bool = False, robot: str | None = None
) -> ProbabilisticActor:
    """Load a policy as a ``TensorDictModule``: raw ``"observation"`` -> ``"action"``.

    Args:
        name_or_path: a shipped policy's robot name (``"walker2d"``) or a policy file path.
        deterministic: act with the distribution's mode instead of sampling (the paper
            evaluates the stochastic policy, the default).
        robot: if given, the file must be a policy of this robot.

    The returned module also has ``.robot``, ``.policy_spec``, ``.config``, ``.results``, ``.path``
    and ``.sha256`` (:func:`policy_digest` of the file).
    """
    shipped = shipped_policies()
    name = os.fspath(name_or_path)
    kind, path, options = parse_policy_name(name)
    if kind != "torchrl-abs":
        return _load_foreign(kind, path, options, robot=robot, deterministic=deterministic)
    path = shipped[name] if name in shipped else name
    if name not in shipped and not os.path.exists(path):
        raise ValueError(
            f"policy must be a file path or a shipped policy name (one of {sorted(shipped)}), "
            f"got {name!r}: no such file"
        )
    if load_policy_file(path).get("adaptation") is not None:
        return load_adaptive(path, deterministic=deterministic, robot=robot)
    return load_actor(path, deterministic=deterministic, robot=robot)
