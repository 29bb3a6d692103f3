"""The body-shape model of each robot: the capsule model (:class:`~.body.BodyModel`) or, for a
robot made of mesh links (``Robot.links``), the mesh-link model (:class:`~.links.LinkBodyModel`)."""

from __future__ import annotations

from torchrl_abs.morphology.base import ShapeModel
from torchrl_abs.morphology.body import BodyModel
from torchrl_abs.morphology.links import LinkBodyModel
from torchrl_abs.robots import Robot, get_robot

__all__ = ["body_model", "check_body_model", "describe_robot", "make_body_model", "part_lines"]

_CACHE: dict[tuple[str, bool], ShapeModel] = {}


def make_body_model(robot: str | Robot, *, render_assets: bool = True) -> ShapeModel:
    """A new body-shape model of a robot: :class:`~torchrl_abs.morphology.links.LinkBodyModel` for
    a robot made of mesh links (``Robot.links``), else :class:`~torchrl_abs.morphology.BodyModel`
    (capsule parts). ``render_assets=False``: its bodies compile without textures (the simulated
    ones, :func:`torchrl_abs.mjcf.drop_render_assets`), same physics."""
    robot = get_robot(robot)
    kind = LinkBodyModel if robot.links else BodyModel
    return kind(robot, render_assets=render_assets)


def body_model(robot: str | Robot, *, render_assets: bool = True) -> ShapeModel:
    """The body-shape model of a robot (:func:`make_body_model`), cached per robot and
    ``render_assets`` (read-only: share it freely)."""
    robot = get_robot(robot)
    key = (robot.name, bool(render_assets))
    cached = _CACHE.get(key)
    if cached is None or cached.robot is not robot:
        cached = _CACHE[key] = make_body_model(robot, render_assets=render_assets)
    return cached


def describe_robot(robot: str | Robot) -> str:
    """What the package makes of a robot, to check before training or attacking it: its file, the
    control step (frame skip x timestep), the episode length and the rules that end an episode, the
    parts each attack changes (with their geoms) and the geoms left out (``torchrl-abs robots --robot
    NAME`` prints it; :func:`~torchrl_abs.robots.register_robot` logs its part lines)."""
    robot = get_robot(robot)
    shape = body_model(robot)
    m = shape.model
    lines = [f"{robot.name}: {robot.resolve_xml_path()}"]
    if robot.gym_id:
        lines.append(f"  Gymnasium: {robot.gym_id}")
    if robot.task is not None:
        task = robot.make_task()
        task.check_model(m)
        dt = float(m.opt.timestep)
        lines.append(
            f"  task {type(task).__name__}: control step {task.frame_skip * dt:g} s (frame_skip {task.frame_skip} "
            f"x timestep {dt:g} s), {task.max_episode_steps} steps an episode"
        )
        lines.append(f"  an episode ends: {_ending(task)}")
    else:
        lines.append("  no task: drawn and exported, not simulated")
    lines.extend(part_lines(shape))
    return "\n".join(lines)


def part_lines(shape: ShapeModel) -> list[str]:
    """The parts of each attack (display name = geom) and the geoms that are not parts."""
    m, robot = shape.model, shape.robot
    lines = []
    for attack, parts in (("length", shape.length_parts), ("thickness", shape.thickness_parts)):
        names = ", ".join(p.name if p.name == p.geom else f"{p.name} ({p.geom})" for p in parts)
        lines.append(f"  {attack} ({len(parts)} parts): {names or 'none'}")
    used = {g for p in shape.parts for g in p.all_geoms}
    other, unnamed = [], {}
    for g in range(m.ngeom):
        if g in used or m.geom_bodyid[g] == 0 or m.geom(g).name in robot.exclude_geoms:
            continue
        if m.geom(g).name:
            other.append(m.geom(g).name)
        else:  # a mesh robot's visual and collision geoms are often unnamed: counted per body
            body = m.body(int(m.geom_bodyid[g])).name or f"body {int(m.geom_bodyid[g])}"
            unnamed[body] = unnamed.get(body, 0) + 1
    other += [f"{body} ({k} unnamed geom{'s' if k > 1 else ''})" for body, k in unnamed.items()]
    if robot.exclude_geoms:
        lines.append(f"  excluded (Robot.exclude_geoms): {', '.join(robot.exclude_geoms)}")
    if other:
        lines.append(f"  not parts (other geoms of the robot): {', '.join(other)}")
    return lines


def _ending(task) -> str:
    if not getattr(task, "terminate_when_unhealthy", True):
        return "at the time limit only"
    rules = task.fall_rules()
    if not rules:
        return "at the time limit, or when the task's healthy() is False"
    return ", or ".join(rules) + ", or at the time limit"


def check_body_model(robot: Robot) -> str:
    """The registry's check that this layer adds (:data:`~torchrl_abs.robots.registry.ROBOT_CHECKS`):
    the robot's body-shape model can be built; returns its part lines (logged at registration)."""
    return "\n".join(part_lines(make_body_model(robot)))
