"""Unitree's humanoids and their pretrained policies (``github.com/unitreerobotics/unitree_rl_gym``),
read from a user's clone of that repository: nothing of it ships with this package.

    >>> from torchrl_abs.robots.unitree import register_unitree
    >>> robot = register_unitree("/path/to/unitree_rl_gym", "g1")  # doctest: +SKIP
    >>> # then: MultiBodyEnv("g1", ...), de_attack.py --robot g1 --policy torchscript:...motion.pt

Three robots, each registered with upstream's MJCF (mesh links, explicit inertials, the floor), the
deploy contract of upstream's deploy config (``deploy/deploy_mujoco/configs/<robot>.yaml``: gains,
default angles, scales, control rate, command; :func:`~torchrl_abs.robots.contract.read_unitree_rl_gym`)
run by :class:`~torchrl_abs.robots.deploy_task.ContractTask`, and the links the body-shape attack
rescales, both thighs and both shins:

========  ======================  ===========================  ===========================
robot     upstream folder         thigh (body, knee offset)    shin (body, ankle offset)
========  ======================  ===========================  ===========================
``h1``    ``h1``                  ``*_hip_pitch_link``, 0.4 m  ``*_knee_link``, 0.4 m
``h1-2``  ``h1_2``                ``*_hip_roll_link``, 0.4 m   ``*_knee_link``, 0.4 m
``g1``    ``g1_description``      ``*_hip_yaw_link``, 0.194 m  ``*_knee_link``, 0.3 m
========  ======================  ===========================  ===========================

Each thigh is the link whose child is the knee, the shin the knee's link down to the ankle. The
hip links above the thigh are the hip motors' housings, a few centimetres each, and the feet are
left out (their soles are the contact that the policy's gait is tuned to; a shape attack on them
is a separate question). The G1's thigh axis (hip yaw to knee) is tilted 24 degrees in its link's
frame; the mesh-link model maps its vertices (:mod:`torchrl_abs.morphology.links`).
"""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass

import yaml

from torchrl_abs.mjcf import MISSING_MESHES
from torchrl_abs.robots.contract import contract_from_dict
from torchrl_abs.robots.deploy_task import contract_robot, contract_task
from torchrl_abs.robots.registry import Link, Robot, get_robot, register_robot

__all__ = [
    "GET_IT",
    "H1_LINKS",
    "UNITREE_ROBOTS",
    "UnitreeRobot",
    "h1_paths",
    "h1_robot",
    "h1_task_settings",
    "register_h1",
    "register_unitree",
    "unitree_paths",
    "unitree_robot",
    "unitree_task_settings",
]

GET_IT = (
    "clone github.com/unitreerobotics/unitree_rl_gym (git clone https://github.com/unitreerobotics/unitree_rl_gym) "
    "and pass the clone's folder"
)


def _legs(thigh: str, shin: str) -> tuple[Link, ...]:
    return tuple(
        Link(f"{side}_{body}", f"{side} {part}")
        for side in ("left", "right")
        for body, part in ((thigh, "thigh"), (shin, "shin"))
    )


@dataclass(frozen=True)
class UnitreeRobot:
    """Where one robot's files sit in a ``unitree_rl_gym`` clone, and what its task adds to upstream's.

    Args:
        name: registry name (``"h1-2"``).
        folder: upstream's name of its config and policy (``h1_2``).
        xml: its scene, relative to the clone.
        links: the links the attack rescales.
        min_base_height: the fall rule's base height (m): about 58% of the standing base (upstream's
            loop has no fall rule; legged_gym ends an episode on a pelvis contact).
    """

    name: str
    folder: str
    xml: tuple[str, ...]
    links: tuple[Link, ...]
    min_base_height: float

    def files(self) -> dict[str, tuple[str, ...]]:
        return {
            "xml": self.xml,
            "config": ("deploy", "deploy_mujoco", "configs", f"{self.folder}.yaml"),
            "policy": ("deploy", "pre_train", self.folder, "motion.pt"),
        }


#: the Unitree humanoids of ``unitree_rl_gym`` (commit 276801e), by registry name
UNITREE_ROBOTS: dict[str, UnitreeRobot] = {
    "h1": UnitreeRobot(
        "h1", "h1", ("resources", "robots", "h1", "scene.xml"), _legs("hip_pitch_link", "knee_link"), 0.6
    ),
    "h1-2": UnitreeRobot(
        "h1-2", "h1_2", ("resources", "robots", "h1_2", "scene.xml"), _legs("hip_roll_link", "knee_link"), 0.6
    ),
    "g1": UnitreeRobot(
        "g1", "g1", ("resources", "robots", "g1_description", "scene.xml"), _legs("hip_yaw_link", "knee_link"), 0.45
    ),
}

#: the H1 links the attack rescales, by their MJCF bodies
H1_LINKS = UNITREE_ROBOTS["h1"].links


def _entry(robot: str) -> UnitreeRobot:
    if robot not in UNITREE_ROBOTS:
        raise ValueError(f"robot must be one of {sorted(UNITREE_ROBOTS)}, got {robot!r}")
    return UNITREE_ROBOTS[robot]


def unitree_paths(asset_root: str | os.PathLike, robot: str = "h1") -> dict[str, str]:
    """One robot's files in a ``unitree_rl_gym`` clone: ``xml``, ``config`` and ``policy`` paths
    (ValueError naming the missing file and where to get it)."""
    entry = _entry(robot)
    root = os.path.abspath(os.path.expanduser(os.fspath(asset_root)))
    if not os.path.isdir(root):
        raise ValueError(f"asset_root {root} is not a folder: {GET_IT}")
    paths = {k: os.path.join(root, *parts) for k, parts in entry.files().items()}
    for key, path in paths.items():
        if not os.path.isfile(path):
            raise ValueError(f"asset_root {root} has no {os.path.relpath(path, root)} ({robot} {key}): {GET_IT}")
    return paths


def unitree_task_settings(config_path: str | os.PathLike) -> dict:
    """The :class:`~torchrl_abs.robots.tasks.PDTask` settings of upstream's deploy yaml."""
    with open(config_path) as f:
        c = yaml.safe_load(f)
    try:
        settings = dict(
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
        num_actions, num_obs = int(c["num_actions"]), int(c["num_obs"])
    except (KeyError, TypeError, ValueError) as e:
        raise ValueError(f"{config_path}: not a unitree_rl_gym deploy config ({type(e).__name__}: {e})") from None
    n = len(settings["default_angles"])
    if num_actions != n or num_obs != 9 + 3 * n + 2:
        raise ValueError(
            f"{config_path}: num_actions {num_actions} and num_obs {num_obs} do not fit {n} default angles "
            f"(upstream's observation of {n} joints has {9 + 3 * n + 2} entries)"
        )
    return settings


def unitree_robot(
    asset_root: str | os.PathLike,
    robot: str = "h1",
    *,
    name: str | None = None,
    episode_seconds: float = 20.0,
    missing_meshes: str = "error",
) -> Robot:
    """A Unitree humanoid of a ``unitree_rl_gym`` clone as a :class:`~torchrl_abs.robots.Robot`.

    Args:
        asset_root: the clone's folder.
        robot: one of :data:`UNITREE_ROBOTS` (``"h1"``, ``"h1-2"``, ``"g1"``).
        name: registry name (default: ``robot``).
        episode_seconds: an episode's length (20 s: 1000 control steps at 50 Hz).
        missing_meshes: ``"error"`` (default) names a mesh file the clone lacks; ``"drop"`` runs
            without the geoms that use it (:mod:`torchrl_abs.mjcf`), recorded by every run.
    """
    entry = _entry(robot)
    if missing_meshes not in MISSING_MESHES:
        raise ValueError(f"missing_meshes must be one of {list(MISSING_MESHES)}, got {missing_meshes!r}")
    paths = unitree_paths(asset_root, robot)
    settings = unitree_task_settings(paths["config"])  # upstream's sizes, checked in its own words
    if round(episode_seconds / (settings["physics_dt"] * settings["decimation"])) < 1:
        raise ValueError(f"episode_seconds must be at least one control period, got {episode_seconds}")
    contract = contract_from_dict(
        {
            "name": name or robot,
            "mjcf": paths["xml"],
            "policy": f"torchscript:{paths['policy']}",
            "read": {"format": "unitree_rl_gym", "file": paths["config"]},
            "min_base_height": entry.min_base_height,
            "missing_meshes": missing_meshes,
            "links": {link.body: link.name for link in entry.links},
        },
        source=paths["config"],
    )
    # the contract's robot (its task: ContractTask of upstream's deploy), with the 1 MiB arena per world
    # (the H1 flailing on the floor under random torques used 66 KB at most; MuJoCo's default would
    # reserve 14.7 MB per world) and where to get the files
    robot = contract_robot(contract)
    steps = round(episode_seconds / (settings["physics_dt"] * settings["decimation"]))

    def task(**overrides):
        return contract_task(contract, **{"max_episode_steps": steps, **overrides})

    task.__qualname__ = "ContractTask"
    return dataclasses.replace(robot, task=task, get_it=GET_IT)


def register_unitree(
    asset_root: str | os.PathLike,
    name: str = "h1",
    *,
    robot: str | None = None,
    missing_meshes: str = "error",
    overwrite: bool = True,
) -> Robot:
    """Register a Unitree humanoid of a ``unitree_rl_gym`` clone under ``name`` (``robot``: which one,
    default ``name``); registering the same files again returns the registered robot."""
    entry = unitree_robot(asset_root, robot or name, name=name, missing_meshes=missing_meshes)
    try:
        if get_robot(name) == entry:
            return get_robot(name)
    except ValueError:
        pass
    return register_robot(entry, overwrite=overwrite)


# the H1's names, as before the H1-2 and the G1 joined it
def h1_paths(asset_root: str | os.PathLike) -> dict[str, str]:
    """The H1 files of a ``unitree_rl_gym`` clone (:func:`unitree_paths` of ``"h1"``)."""
    return unitree_paths(asset_root, "h1")


h1_task_settings = unitree_task_settings


def h1_robot(asset_root: str | os.PathLike, *, name: str = "h1", episode_seconds: float = 20.0) -> Robot:
    """The Unitree H1 of a ``unitree_rl_gym`` clone (:func:`unitree_robot` of ``"h1"``)."""
    return unitree_robot(asset_root, "h1", name=name, episode_seconds=episode_seconds)


def register_h1(asset_root: str | os.PathLike, *, name: str = "h1", overwrite: bool = True) -> Robot:
    """Register the H1 of a ``unitree_rl_gym`` clone under ``name`` (:func:`register_unitree`)."""
    return register_unitree(asset_root, name, robot="h1", overwrite=overwrite)
