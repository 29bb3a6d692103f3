"""Everything an attack checks before it writes anything, the checks that read files, memory, the
policy or OpenGL included: :func:`preflight`. :meth:`AttackConfig.resolved` is the pure part
(values, presets, seed streams); this adds what depends on the machine.

    >>> from torchrl_abs.attack import AttackConfig, preflight
    >>> checked = preflight(AttackConfig(robot="walker2d", render=False))
    >>> checked.config.policy, checked.config.policy_sha256 is not None, checked.policy is not None
    ('walker2d', True, True)
"""

from __future__ import annotations

from dataclasses import dataclass

from torchrl_abs.attack.config import AttackConfig
from torchrl_abs.choices import MISSING_MESHES
from torchrl_abs.evaluation import check_memory, check_worker_memory, max_workers, require_ray
from torchrl_abs.morphology import body_model
from torchrl_abs.policies import canonical_policy_name, load_policy, shipped_policies
from torchrl_abs.robots import get_robot, load_robot_modules, provide_robot, robot_names
from torchrl_abs.viz import check_rendering

__all__ = ["Checked", "preflight"]


@dataclass(frozen=True)
class Checked:
    """A config ready to run and what checking it loaded.

    Attributes:
        config: the resolved config, its policy named canonically with the file's SHA-256.
        policy: the policy loaded from ``config.policy`` (the one the run uses: it is loaded once),
            or ``None`` when :func:`preflight` was told not to load it.
    """

    config: AttackConfig
    policy: object | None


def preflight(config: AttackConfig, *, policy: bool = True, rendering: bool = True) -> Checked:
    """``config`` resolved and checked against this machine; ValueError naming the setting.

    In order: the robot modules of ``register`` are imported and a robot read from its upstream
    repository (``asset_root``) is registered; :meth:`AttackConfig.resolved`; the memory the
    worlds (and worker processes) need; Ray, for ``backend="ray"``; with ``policy``, the policy
    file is loaded (missing, corrupt, another robot's: ValueError) and its digest recorded; with
    ``rendering`` (and ``config.render``), offscreen OpenGL.
    """
    load_robot_modules(tuple(config.register))
    if config.missing_meshes not in MISSING_MESHES:
        raise ValueError(f"missing-meshes must be one of {list(MISSING_MESHES)}, got {config.missing_meshes!r}")
    # h1, h1-2, g1: registered from the user's clone
    asset_root = provide_robot(config.robot, config.asset_root, missing_meshes=config.missing_meshes)
    contract = getattr(get_robot(config.robot), "contract", None) if config.robot in robot_names() else None
    if contract is not None:  # a deploy contract's robot: workers and resumes register it from its file
        asset_root = asset_root or contract.source
        config = config.replace(robot_sha256=contract.digest())
    cfg = config.replace(asset_root=asset_root).resolved()
    # the same figure as the Evaluator's own check: it is built with all the worlds asked for
    check_memory(cfg.worlds, cfg.max_episode_steps, body_model(cfg.robot).model.nu)
    if cfg.env == "parallel":  # and the worker processes a ParallelEnv will start
        check_worker_memory(min(cfg.worlds, max_workers()))
    if cfg.backend == "ray":
        try:
            require_ray()
        except ImportError as e:
            raise ValueError(str(e)) from None
    loaded = None
    if policy:
        name = _policy_name(cfg.policy, cfg.robot)
        # missing, corrupt or mismatched: ValueError now. The digest names the exact file: a shipped
        # name moves to a newer policy when one is shipped, and a resumed run must not switch.
        loaded = load_policy(name, robot=cfg.robot, deterministic=cfg.deterministic)
        cfg = cfg.replace(policy=name, policy_sha256=loaded.sha256)
        body = getattr(getattr(loaded, "policy_spec", None), "body_observation", None)
        if body is not None and body[0] != cfg.attack:
            raise ValueError(
                f"attack: the policy observes its body's {body[0]} deltas, so it is attacked in that space "
                f"(attack {body[0]!r}), not {cfg.attack!r}"
            )
        if body is not None and cfg.env != "batched":
            raise ValueError("env: the policy observes its own body, which Gymnasium workers do not show it")
    if rendering and cfg.render:
        try:
            check_rendering()
        except RuntimeError as e:
            raise ValueError(f"{e}; or pass render=False (--no-render)") from None
    return Checked(cfg, loaded)


def _policy_name(policy: str | None, robot: str) -> str:
    """``policy`` as a run records it: a shipped name stays a name, a path becomes absolute; none:
    the robot's shipped policy."""
    if policy is not None:
        return canonical_policy_name(policy)
    if robot not in shipped_policies():
        raise ValueError(
            f"no shipped policy for robot {robot!r} (shipped: {sorted(shipped_policies())}): "
            "train one with recipes/ppo_train.py and pass policy (--policy)"
        )
    return robot
