"""The robot registry: everything the package knows about a robot, in one place (data only).

A robot is an MJCF file read as it is installed (Gymnasium's and dm_control's files are
read, never modified), the locomotion task its worlds run (observation, reward, termination),
the Gymnasium id of that task when there is one, the paper's DE population size, and a table
of display names for its geoms so that reports use the names of the paper's tables ("right
thigh", "left back foot", ...). Which parts exist, their lengths and thicknesses are derived
from the MJCF itself by :mod:`torchrl_abs.morphology`; nothing here is a hand-typed
coordinate. The body-shape models, the batched env, training, the attack and the benchmarks all
read this registry; it imports none of them.

Adding a robot::

    >>> from torchrl_abs.robots import Robot, register_robot
    >>> register_robot(Robot(name="my-hopper", xml_path="/path/to/hopper.xml"))  # doctest: +SKIP
"""

from __future__ import annotations

import importlib
import importlib.util
import logging
import os
import sys
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib.metadata import entry_points

import mujoco

from torchrl_abs.choices import not_one_of
from torchrl_abs.io import note_asset_root
from torchrl_abs.mjcf import MISSING_MESHES, drop_missing_meshes, missing_meshes, missing_meshes_error, stand_in_record
from torchrl_abs.robots.tasks import initial_health

__all__ = [
    "PROVIDED_ROBOTS",
    "ROBOT_CHECKS",
    "Link",
    "Robot",
    "check_initial_health",
    "get_robot",
    "get_task",
    "load_robot_modules",
    "prepare_robot",
    "provide_robot",
    "register_robot",
    "robot_names",
    "simulated_robots",
    "validate_robot",
]


@dataclass(frozen=True)
class Link:
    """A link of a mesh robot that the body-shape attack rescales (:mod:`torchrl_abs.morphology.links`).

    Args:
        body: MJCF name of the link's body.
        name: display name (``"left thigh"``).
        child: the child body whose joint ends the link (its length is the offset from the link's
            joint to that joint); ``None``: the link's only child body.
        length: the link has a length (needs a child); ``False``: thickness only.
        axis: the link's axis in its frame when it has no length (``"x"``, ``"y"`` or ``"z"``).
        end: for a link whose length ends at its foot rather than at a child body's joint (a
            quadruped's calf that holds its foot sphere: the Go1's ``FL_calf``): the name of a site
            of the link's body (the Go1's ``FL`` site, at the foot sphere's centre), else of a geom
            of it (its centre); the length is the offset from the link's joint to that point.
            ``None``: the length ends at ``child``'s joint.
    """

    body: str
    name: str
    child: str | None = None
    length: bool = True
    axis: str | None = None
    end: str | None = None

    def __post_init__(self):
        if self.axis is not None and self.axis not in ("x", "y", "z"):
            raise ValueError(f"Link {self.body!r}: axis must be one of ['x', 'y', 'z'] or None, got {self.axis!r}")
        if self.end is not None and (self.child is not None or not self.length):
            raise ValueError(
                f"Link {self.body!r}: end={self.end!r} ends the link's length at its foot: it takes no child and "
                "needs length=True"
            )


@dataclass(frozen=True)
class Robot:
    """One robot: its MJCF and the display names of its parts.

    Args:
        name: registry key, e.g. ``"walker2d"``.
        xml_path: path of the MJCF file, or a callable returning it (resolved lazily so that
            importing this module does not import gymnasium or dm_control).
        part_names: geom name -> display name. Geoms not listed keep their MJCF name with
            underscores turned into spaces. Order of parts is always the MJCF order.
        gym_id: the Gymnasium id whose task this robot runs (``None`` if none).
        exclude_geoms: geoms that are not body parts (e.g. decorations).
        task: factory ``task(**overrides) -> Task`` of the locomotion task the batched env
            runs for this robot (``None``: the robot has a body-shape model but no task, so it
            can be drawn and exported, not simulated, trained or attacked).
        paper_pop_size: the DE population size of the paper's experiments (2 x its thickness
            dimensions); ``None``: the attack uses 2 x the dimensions of the searched space.
        arena_bytes: the MuJoCo arena of each world's ``MjData`` (contacts, constraints and the
            solver's stack), in bytes; it overrides the MJCF's ``<size memory>``. ``None``: the
            MJCF's own, else MuJoCo's default (6-15 MB for the built-in robots, of which their tasks
            touch under 50 KB). A world that runs out of it stops the run with
            :class:`~torchrl_abs.envs.worlds.ArenaOverflowError`, never silently.
        links: for a robot made of mesh links (explicit inertials, no capsules): the links the
            attack rescales, in any order (parts follow the MJCF's order); their lengths and
            thicknesses are read from the MJCF. Empty (default): the parts are the MJCF's
            capsules, cylinders and spheres.
        missing_meshes: a mesh file of the MJCF that is absent or empty: ``"error"`` (default)
            names it; ``"drop"`` removes the geoms that use it (:mod:`torchrl_abs.mjcf`), a
            stand-in that runs record (:meth:`stand_ins`).
        get_it: where to get the robot's files, for error messages (``"git clone ..."``).
        edit_spec: a function that edits the freshly read ``MjSpec`` in place before anything else
            (a deploy contract's physics dt and armature, :mod:`torchrl_abs.robots.contract`).
        contract: the deploy contract the robot was registered from (``None``: none).
    """

    name: str
    xml_path: str | Callable[[], str]
    part_names: dict[str, str] = field(default_factory=dict)
    gym_id: str | None = None
    exclude_geoms: tuple[str, ...] = ()
    task: Callable[..., object] | None = None
    paper_pop_size: int | None = None
    arena_bytes: int | None = None
    links: tuple[Link, ...] = ()
    missing_meshes: str = "error"
    get_it: str | None = None
    edit_spec: Callable[[mujoco.MjSpec], None] | None = None
    contract: object | None = None

    def make_task(self, **overrides):
        """The robot's task with keyword overrides of its constants (ValueError without one)."""
        if self.task is None:
            raise ValueError(f"robot {self.name!r} has no task: register it with Robot(task=...) to simulate it")
        return self.task(**overrides)

    def resolve_xml_path(self) -> str:
        path = self.xml_path() if callable(self.xml_path) else self.xml_path
        if not isinstance(path, str | os.PathLike):
            raise FileNotFoundError(
                f"robot {self.name!r}: xml_path must be the path of its MJCF file (or a function returning it), "
                f"got {type(path).__name__}"
            )
        path = os.fspath(path)
        if not os.path.isfile(path):
            raise FileNotFoundError(f"MJCF file of robot {self.name!r} not found: {path}")
        return path

    def load_spec(self):
        """The robot's MJCF as a fresh ``mujoco.MjSpec``, with the stand-in for missing mesh files when
        ``missing_meshes="drop"`` (ValueError naming every missing file otherwise)."""
        path = self.resolve_xml_path()
        spec = mujoco.MjSpec.from_file(path)
        missing = missing_meshes(spec)
        if missing:
            if self.missing_meshes != "drop":
                raise missing_meshes_error(f"robot {self.name!r} ({path})", missing, self.get_it)
            drop_missing_meshes(spec, missing)
        if self.edit_spec is not None:
            self.edit_spec(spec)
        return spec

    def stand_ins(self) -> list[dict]:
        """What this robot's runs replace (JSON records of :func:`torchrl_abs.mjcf.stand_in_record`):
        empty for the complete robot."""
        if self.missing_meshes != "drop":
            return []
        return stand_in_record(missing_meshes(mujoco.MjSpec.from_file(self.resolve_xml_path())))

    def display_name(self, geom_name: str) -> str:
        return self.part_names.get(geom_name, geom_name.replace("_", " "))


_REGISTRY: dict[str, Robot] = {}


def robot_names() -> list[str]:
    """Names of the registered robots."""
    return list(_REGISTRY)


def simulated_robots() -> list[str]:
    """Names of the registered robots that have a task (the batched env can run them)."""
    return [name for name, robot in _REGISTRY.items() if robot.task is not None]


def get_robot(name: str | Robot) -> Robot:
    """Look a robot up by name (a :class:`Robot` is returned as it is)."""
    if isinstance(name, Robot):
        return name
    try:
        return _REGISTRY[name]
    except (KeyError, TypeError):
        raise ValueError(_unknown_robot(name, robot_names())) from None


def get_task(robot, **overrides):
    """The task of a registered robot (its :attr:`Robot.task`), with keyword overrides of its constants."""
    if not isinstance(robot, Robot) and robot not in simulated_robots():
        raise ValueError(_unknown_robot(robot, simulated_robots()))
    entry = get_robot(robot)
    if entry.task is None:
        raise ValueError(f"robot must be one of {simulated_robots()} for the batched env, got {entry.name!r}")
    return entry.make_task(**overrides)


def _unknown_robot(name, known: list[str]) -> str:
    """A name that is none of ``known``: every one of them, the robots read from their upstream
    repository (:data:`PROVIDED_ROBOTS`) and the closest name; for a provided robot not read
    yet, where to get it."""
    if isinstance(name, str) and name in PROVIDED_ROBOTS and name not in _REGISTRY:
        _, env, get = PROVIDED_ROBOTS[name]
        return (
            f"robot {name!r} is read from a clone of its upstream repository: {get}, then pass its folder "
            f"as asset_root (--asset-root) or set {env}"
        )
    provided = [n for n in PROVIDED_ROBOTS if n not in known]
    how = {"read from a clone of their upstream repository with --asset-root": provided} if provided else {}
    return not_one_of("robot", name, known, also=how)


def register_robot(robot: Robot, *, overwrite: bool = False, validate: bool = True) -> Robot:
    """Add a robot to the registry so that every part of the package can use it by name.

    With ``validate`` (default) the robot is checked first, with a message naming the robot and
    its file: the MJCF exists, parses and compiles; every geom named in ``part_names`` exists;
    the checks of :data:`ROBOT_CHECKS` pass (the body-shape model finds its parts); the task
    (if any) fits the model (its indices within ``qpos``, an observation and at least one
    actuator); and the untouched robot, reset as the task resets it, is healthy
    (:func:`check_initial_health`: a message naming the rule, the value and what to set).
    """
    if not isinstance(robot, Robot):
        raise ValueError(f"robot must be a Robot, got {type(robot).__name__}")
    if not isinstance(robot.name, str) or not robot.name:
        raise ValueError(f"robot name must be a non-empty string, got {robot.name!r}")
    if robot.name in _REGISTRY and not overwrite:
        raise ValueError(f"robot {robot.name!r} is already registered (pass overwrite=True)")
    summary = validate_robot(robot) if validate else []
    _REGISTRY[robot.name] = robot
    if summary:
        _log.info("registered robot %r:\n%s", robot.name, "\n".join(summary))
    return robot


_log = logging.getLogger(__name__)


#: checks that the layers above the registry add to :func:`validate_robot` (each raises ValueError, and
#: may return a line of text that registration logs), as callables or ``"module:function"`` names
#: imported when a robot is validated (as :data:`PROVIDED_ROBOTS` names its registering functions): the
#: body-shape model's (its parts, links and their axes are found; it returns the parts of each
#: attack), so a robot it cannot model is refused at registration, whatever else was imported first.
#: The registry itself imports none of them at import.
ROBOT_CHECKS: list[Callable[[Robot], str | None] | str] = ["torchrl_abs.morphology.models:check_body_model"]


def validate_robot(robot: Robot) -> list[str]:
    """ValueError naming the robot and its file if the robot cannot be built, simulated or attacked;
    else what registration logs: the control step and the parts of each attack (lines of text)."""
    try:
        path = robot.resolve_xml_path()
    except FileNotFoundError as e:
        raise ValueError(str(e)) from None
    where = f"robot {robot.name!r} ({path})"
    arena = robot.arena_bytes
    if arena is not None and (isinstance(arena, bool) or not isinstance(arena, int) or not 1 << 14 <= arena <= 1 << 36):
        raise ValueError(f"{where}: arena_bytes must be an integer in [16 KiB, 64 GiB] (or None), got {arena!r}")
    if robot.missing_meshes not in MISSING_MESHES:
        raise ValueError(f"{where}: missing_meshes must be one of {list(MISSING_MESHES)}, got {robot.missing_meshes!r}")
    try:
        spec = robot.load_spec()
    except ValueError as e:
        if "mesh file" in str(e):
            raise
        raise ValueError(f"{where}: the MJCF does not load: {str(e).strip()[:300]}") from None
    try:
        model = spec.compile()
    except Exception as e:  # mujoco raises ValueError for parse and compile errors
        raise ValueError(f"{where}: the MJCF does not load: {str(e).strip()[:300]}") from None
    geoms = {model.geom(g).name for g in range(model.ngeom)}
    missing = sorted(set(robot.part_names) - geoms)
    if missing:
        raise ValueError(f"{where}: part_names names geoms the MJCF does not have: {missing}")
    summary = []
    for check in ROBOT_CHECKS:
        if isinstance(check, str):  # "module:function" of a layer above, imported when first needed
            module, function = check.split(":")
            check = getattr(importlib.import_module(module), function)
        try:
            line = check(robot)
        except ValueError as e:
            raise ValueError(f"{where}: {e}") from None
        if line:
            summary.append(line)
    if robot.task is None:
        return summary
    try:
        task = robot.make_task()
    except Exception as e:
        raise ValueError(f"{where}: its task cannot be made: {type(e).__name__}: {e}") from None
    if model.nu < 1:
        raise ValueError(f"{where}: the model has no actuator for a policy to drive")
    for name in ("skip_qpos", "z_index", "angle_index"):
        index = getattr(task, name, None)
        if index is not None and not 0 <= index < model.nq:
            raise ValueError(f"{where}: task {name} = {index} is outside qpos (nq = {model.nq})")
    try:
        dim = task.obs_dim(model.nq, model.nv, model.nbody)
        task.check_model(model)
    except Exception as e:
        raise ValueError(f"{where}: the task does not fit the model: {type(e).__name__}: {e}") from None
    if dim < 1:
        raise ValueError(f"{where}: the task observes nothing (observation size {dim})")
    check_initial_health(task, model, where)
    dt = float(model.opt.timestep)
    step = f"  control step {task.frame_skip * dt:g} s: frame_skip {task.frame_skip} x the MJCF's timestep {dt:g} s"
    return [step, *summary]


def check_initial_health(task, model: mujoco.MjModel, where: str) -> None:
    """ValueError naming every healthy rule that the untouched robot, reset as its task resets it,
    breaks (with the value and what to set): such a robot would end every episode at its first step."""
    if not getattr(task, "terminate_when_unhealthy", True):
        return
    reasons = initial_health(task, model)
    if reasons:
        raise ValueError(
            f"{where}: the untouched robot is unhealthy at reset, so every episode would end at its first "
            "step: " + "; ".join(reasons)
        )


#: robots whose files the user supplies (a clone of their upstream repository, ``asset_root``):
#: name -> (``module:function`` registering it from that folder, the environment variable naming the
#: folder when ``asset_root`` is not given, where to get the files)
PROVIDED_ROBOTS: dict[str, tuple[str, str, str]] = {
    name: (
        "torchrl_abs.robots.unitree:register_unitree",
        "UNITREE_RL_GYM",
        "git clone https://github.com/unitreerobotics/unitree_rl_gym",
    )
    for name in ("h1", "h1-2", "g1")
}
#: the deploy contracts shipped with the package (:mod:`torchrl_abs.robots.contract`), each read against
#: the folder of its robot's files
PROVIDED_ROBOTS.update(
    {
        name: (
            "torchrl_abs.robots.deploy_task:register_shipped",
            "TORCHRL_ABS_" + name.upper().replace("-", "_"),
            "the files of torchrl_abs/assets/contracts/" + name.replace("-", "_") + ".yaml (docs/contracts.md)",
        )
        for name in (
            "unitree-rl-lab-g1",
            "unitree-rl-mjlab-g1",
            "playground-g1",
            "playground-go1",
            "playground-t1",
            "playground-berkeley-humanoid",
        )
    }
)


def provide_robot(name: str, asset_root: str | None = None, *, missing_meshes: str = "error") -> str | None:
    """Register a robot of :data:`PROVIDED_ROBOTS` from its asset folder (``asset_root``, else the
    folder its environment variable names); other names are left alone. Returns the folder used
    (absolute), or ``None``. ValueError naming where to get the files when there is none.

    ``asset_root`` may also be a deploy contract file (``.yaml``): the robot it registers, which must
    be ``name`` (:func:`torchrl_abs.robots.deploy_task.register_contract`).

    ``missing_meshes``: what to do with a mesh file the folder lacks (``"error"``, ``"drop"``:
    :mod:`torchrl_abs.mjcf`)."""
    if missing_meshes not in MISSING_MESHES:
        raise ValueError(f"missing_meshes must be one of {list(MISSING_MESHES)}, got {missing_meshes!r}")
    if asset_root is not None and os.fspath(asset_root).endswith((".yaml", ".yml")):  # a deploy contract file
        path = os.path.abspath(os.path.expanduser(os.fspath(asset_root)))
        robot = importlib.import_module("torchrl_abs.robots.deploy_task").register_contract(
            path, missing_meshes=None if missing_meshes == "error" else missing_meshes
        )
        if robot.name != name:
            raise ValueError(
                f"the contract {path} registers robot {robot.name!r}, not {name!r}: drop --robot or make them agree"
            )
        return path
    if name not in PROVIDED_ROBOTS:
        if asset_root is not None:
            raise ValueError(
                f"asset_root is for the robots read from their files ({', '.join(sorted(PROVIDED_ROBOTS))}) "
                f"or a deploy contract file (.yaml), not {name!r}"
            )
        if missing_meshes != "error":
            raise ValueError(
                f"missing_meshes is for the robots {sorted(PROVIDED_ROBOTS)}; a registered robot sets "
                f"Robot(missing_meshes=...) itself, not {name!r}"
            )
        return None
    target, env, get = PROVIDED_ROBOTS[name]
    root = asset_root or os.environ.get(env)
    if not root:
        raise ValueError(
            f"robot {name!r} is read from a clone of its upstream repository: {get}, then pass its "
            f"folder as asset_root (--asset-root) or set {env}"
        )
    module, function = target.split(":")
    root = os.path.abspath(os.path.expanduser(root))
    getattr(importlib.import_module(module), function)(root, name=name, missing_meshes=missing_meshes)
    note_asset_root(root)  # run folders record the files under it relative to it (io.portable)
    return root


def prepare_robot(
    name: str | None, *, register=(), asset_root: str | None = None, missing_meshes: str = "error"
) -> str | None:
    """The one way a run makes its robot available: the ``register`` modules imported
    (:func:`load_robot_modules`), then ``name`` registered from its files where it is read from them
    (:func:`provide_robot`; ``name=None``: the modules only). Returns :func:`provide_robot`'s folder."""
    load_robot_modules(tuple(register or ()))
    if name is None:
        return None
    return provide_robot(name, asset_root, missing_meshes=missing_meshes)


def load_robot_modules(modules) -> list[str]:
    """Import modules that register robots (``--register mypkg.robots``); ValueError naming the module
    and what went wrong when one is missing, raises while it is imported (a robot it registers that
    :func:`validate_robot` refuses, a typo, a ``SyntaxError``) or calls ``sys.exit``.

    Modules listed by installed packages under the entry-point group ``torchrl_abs.robots`` are
    imported too, once: a package that ships robots makes them available to every recipe.
    """
    if isinstance(modules, str):
        raise ValueError(f"register must be a list of module names, got {modules!r}")
    modules = list(modules)
    if not all(isinstance(m, str) and m for m in modules):
        raise ValueError(f"register must be a list of module names, got {modules!r}")
    loaded = []
    for name in [*_entry_point_modules(), *modules]:
        if name in _LOADED_MODULES:
            continue
        before = dict(_REGISTRY)
        try:
            _import_registering(name)
        except BaseException:  # a module that fails registers nothing: the robots it added are taken back
            _REGISTRY.clear()
            _REGISTRY.update(before)
            raise
        _LOADED_MODULES.add(name)
        loaded.append(name)
    return loaded


def _import_registering(name: str) -> None:
    """Import one ``--register`` module; its failures as one ValueError naming it."""
    try:
        importlib.import_module(name)
    except ImportError as e:
        raise ValueError(f"register: cannot import module {name!r} ({e})") from None
    except SystemExit as e:
        sys.modules.pop(name, None)
        raise ValueError(
            f"register: module {name!r} called sys.exit({e.code!r}) while it was imported; a module that "
            "registers robots must not exit"
        ) from None
    except Exception as e:  # the user's module: whatever it raises is named, with its place
        sys.modules.pop(name, None)
        where = _raised_at(e, name)
        raise ValueError(f"register: importing module {name!r} raised {type(e).__name__}: {e}{where}") from None


def _raised_at(error: BaseException, module: str) -> str:
    """`` (file:line)`` of the innermost frame of ``error`` in the user's module (or a SyntaxError's place)."""
    if isinstance(error, SyntaxError) and error.filename:
        return f" ({error.filename}:{error.lineno})"
    try:
        spec = importlib.util.find_spec(module) if module not in sys.modules else None
    except Exception:  # its parent package raises on import too: the traceback's frames alone
        spec = None
    origin = getattr(spec, "origin", None)
    frames = traceback.extract_tb(error.__traceback__)
    mine = [f for f in frames if origin and os.path.abspath(f.filename) == os.path.abspath(origin)]
    last = (mine or frames[-1:] or [None])[-1]
    return f" ({last.filename}:{last.lineno})" if last is not None else ""


_LOADED_MODULES: set[str] = set()


def _entry_point_modules() -> list[str]:
    try:
        return [ep.value.split(":")[0] for ep in entry_points(group="torchrl_abs.robots")]
    except Exception:  # a broken installation's metadata must not break the registry
        return []
