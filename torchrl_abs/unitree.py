"""Unitree's robots and pretrained policies (``github.com/unitreerobotics/unitree_rl_gym``), read
from a user's clone of that repository: nothing of it ships with this package.

    >>> from torchrl_abs.unitree import register_h1
    >>> robot = register_h1("/path/to/unitree_rl_gym")  # doctest: +SKIP
    >>> # then: MultiBodyEnv("h1", ...), de_attack.py --robot h1 --policy torchscript:...motion.pt

The H1 is registered with its MJCF (``resources/robots/h1/scene.xml``: mesh links, explicit
inertials, the floor), a :class:`~torchrl_abs.envs.tasks.PDTask` built from upstream's deploy
config (``deploy/deploy_mujoco/configs/h1.yaml``: gains, default angles, scales, control rate,
command) and the links the body-shape attack rescales: both thighs (hip pitch to knee,
0.4 m) and both shins (knee to ankle, 0.4 m).
"""

from __future__ import annotations

import os

from torchrl_abs.robots import Link, Robot, get_robot, register_robot

__all__ = ["H1_LINKS", "h1_paths", "h1_robot", "h1_task_settings", "register_h1"]

#: the H1 links the attack rescales, by their MJCF bodies
H1_LINKS = (
    Link("left_hip_pitch_link", "left thigh"),
    Link("left_knee_link", "left shin"),
    Link("right_hip_pitch_link", "right thigh"),
    Link("right_knee_link", "right shin"),
)

_H1_FILES = {
    "xml": ("resources", "robots", "h1", "scene.xml"),
    "config": ("deploy", "deploy_mujoco", "configs", "h1.yaml"),
    "policy": ("deploy", "pre_train", "h1", "motion.pt"),
}

GET_IT = (
    "clone github.com/unitreerobotics/unitree_rl_gym (git clone https://github.com/unitreerobotics/unitree_rl_gym) "
    "and pass the clone's folder"
)


def h1_paths(asset_root: str | os.PathLike) -> dict[str, str]:
    """The H1 files of a ``unitree_rl_gym`` clone: ``xml``, ``config`` and ``policy`` paths
    (ValueError naming the missing file and where to get it)."""
    root = os.path.abspath(os.fspath(asset_root))
    if not os.path.isdir(root):
        raise ValueError(f"asset_root {root} is not a folder: {GET_IT}")
    paths = {k: os.path.join(root, *parts) for k, parts in _H1_FILES.items()}
    for key, path in paths.items():
        if not os.path.isfile(path):
            raise ValueError(f"asset_root {root} has no {os.path.relpath(path, root)} ({key}): {GET_IT}")
    return paths


def h1_task_settings(config_path: str | os.PathLike) -> dict:
    """The :class:`~torchrl_abs.envs.tasks.PDTask` settings of upstream's deploy yaml."""
    import yaml

    with open(config_path) as f:
        c = yaml.safe_load(f)
    try:
        return dict(
            kp=tuple(float(x) for x in c["kps"]),
            kd=tuple(float(x) for x in c["kds"]),
            default_angles=tuple(float(x) for x in c["default_angles"]),
            action_scale=float(c["action_scale"]),
            ang_vel_scale=float(c["ang_vel_scale"]),
            dof_pos_scale=float(c["dof_pos_scale"]),
            dof_vel_scale=float(c["dof_vel_scale"]),
            cmd_scale=tuple(float(x) for x in c["cmd_scale"]),
            command=tuple(float(x) for x in c["cmd_init"]),
            physics_dt=float(c["simulation_dt"]),
            decimation=int(c["control_decimation"]),
        )
    except (KeyError, TypeError, ValueError) as e:
        raise ValueError(f"{config_path}: not a unitree_rl_gym deploy config ({type(e).__name__}: {e})") from None


def h1_robot(asset_root: str | os.PathLike, *, name: str = "h1", episode_seconds: float = 20.0) -> Robot:
    """The Unitree H1 of a ``unitree_rl_gym`` clone as a :class:`~torchrl_abs.robots.Robot`."""
    from torchrl_abs.envs.tasks import PDTask

    paths = h1_paths(asset_root)
    settings = h1_task_settings(paths["config"])
    steps = round(episode_seconds / (settings["physics_dt"] * settings["decimation"]))
    if steps < 1:
        raise ValueError(f"episode_seconds must be at least one control period, got {episode_seconds}")

    def task(**overrides):
        return PDTask(**{**settings, "max_episode_steps": steps, **overrides})

    task.__qualname__ = "PDTask"
    # 1 MiB of arena per world: the H1 flailing on the floor under random torques used 66 KB at most
    # (MuJoCo's default would reserve 14.7 MB per world)
    return Robot(name=name, xml_path=paths["xml"], task=task, links=H1_LINKS, arena_bytes=1 << 20)


def register_h1(asset_root: str | os.PathLike, *, name: str = "h1", overwrite: bool = True) -> Robot:
    """Register the H1 of a ``unitree_rl_gym`` clone under ``name`` (again: the same files replace it)."""
    robot = h1_robot(asset_root, name=name)
    try:
        if get_robot(name) == robot:
            return get_robot(name)
    except ValueError:
        pass
    return register_robot(robot, overwrite=overwrite)
