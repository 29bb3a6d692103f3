"""Offscreen pictures of bodies: colour-coded adversarial bodies, walking animations, filmstrips.

Rendering uses MuJoCo's offscreen context. On a machine without a display set ``MUJOCO_GL``
before ``mujoco`` is imported: ``MUJOCO_GL=egl`` (Mesa's EGL: Debian packages ``libegl1`` and
``libgl1-mesa-dri``) or ``MUJOCO_GL=osmesa`` (``libosmesa6``). The recipes set ``egl`` by
default, and so does ``import torchrl_abs`` when nothing chose a backend, there is no display
and ``mujoco`` was not imported before it. Without a working backend :func:`check_rendering`
raises a ``RuntimeError`` naming the fix; nothing else in the project needs OpenGL.

Colour code (the paper's Figs. 3, 5, 7): a part that the attack made longer or thicker is blue,
shorter or thinner red, with intensity ``|delta| / eps``; untouched parts are grey. The pictures
carry that key: body.png a colour scale, filmstrip.png a legend under the frames, which also
names the greyed frames (those after the robot's fall, the first titled with its time).
"""

from __future__ import annotations

import copy
import os

import mujoco
import numpy as np
import torch

from torchrl_abs.evaluation import Evaluator
from torchrl_abs.report import pyplot, save_figure
from torchrl_abs.seeds import FINAL_SEED_BASE

__all__ = [
    "GL_HELP",
    "BodyCamera",
    "body_views",
    "check_rendering",
    "colour_body",
    "filmstrip",
    "filmstrip_figure",
    "part_colours",
    "record_episode",
    "render_attack",
    "render_body",
    "robot_box",
    "robot_geoms",
    "show_robot",
    "side_by_side",
    "side_parts",
    "write_video",
]

GL_HELP = (
    "offscreen rendering needs an OpenGL backend: set MUJOCO_GL=egl (apt-get install libegl1 libgl1-mesa-dri) "
    "or MUJOCO_GL=osmesa (apt-get install libosmesa6) before starting Python"
)
NEUTRAL = np.array([0.72, 0.72, 0.72, 1.0])
BLUE = np.array([0.05, 0.25, 0.95, 1.0])
RED = np.array([0.95, 0.1, 0.05, 1.0])
#: the steps simulated when :func:`record_episode` draws its first frame (it draws after a step)
FIRST_FRAME_STEP = 1


def check_rendering() -> None:
    """Raise a RuntimeError naming the fix if MuJoCo cannot render offscreen here."""
    try:
        model = mujoco.MjModel.from_xml_string("<mujoco><worldbody><geom size='.1'/></worldbody></mujoco>")
        with mujoco.Renderer(model, 8, 8) as r:
            r.update_scene(mujoco.MjData(model))
            r.render()
    except Exception as e:  # missing libraries, no display, wrong MUJOCO_GL
        raise RuntimeError(f"{GL_HELP} (MUJOCO_GL={os.environ.get('MUJOCO_GL')!r}; error: {e})") from None


def robot_geoms(model: mujoco.MjModel) -> np.ndarray:
    """Mask of the robot's geoms: those of the moving bodies of the kinematic tree with the most
    bodies (the floor, a static terrain body and the world's geoms are not the robot's)."""
    moving = np.flatnonzero(model.body_weldid != 0)
    if moving.size == 0:  # nothing moves: every body but the world
        return model.geom_bodyid != 0
    roots, counts = np.unique(model.body_rootid[moving], return_counts=True)
    bodies = moving[model.body_rootid[moving] == roots[np.argmax(counts)]]
    return np.isin(model.geom_bodyid, bodies)


def _default_groups() -> np.ndarray:
    """The geom groups MuJoCo draws by default (0, 1 and 2)."""
    return np.flatnonzero(np.asarray(mujoco.MjvOption().geomgroup))


def show_robot(model: mujoco.MjModel, geom_ids=(), *, copy_model: bool = True) -> mujoco.MjModel:
    """``model``, or a copy of it where the robot's geoms that MuJoCo would not draw are drawn.

    MuJoCo's renderer shows geom groups 0-2 only; scenes stripped of their visual meshes (MuJoCo
    Playground's) keep the robot in group 3, where it is invisible. A body of the robot none of
    whose geoms is in a drawn group, and the geoms ``geom_ids`` (a part) of a body none of which
    is drawn, move to group 0. Bodies that have a drawn geom keep their groups: a link with a
    visual mesh and a hidden collision geom is drawn once, as before. ``copy_model=False``
    changes ``model`` itself. Only the render model changes: groups take no part in physics.
    """
    shown = np.isin(model.geom_group, _default_groups())
    robot = robot_geoms(model)
    units = [np.flatnonzero(robot & (model.geom_bodyid == b)) for b in np.unique(model.geom_bodyid[robot])]
    ids = np.unique(np.asarray(list(geom_ids), dtype=int))
    units += [ids[model.geom_bodyid[ids] == b] for b in np.unique(model.geom_bodyid[ids])]
    hidden = [u for u in units if u.size and not shown[u].any()]
    if not hidden:
        return model
    m = copy.deepcopy(model) if copy_model else model
    for u in hidden:
        m.geom_group[u] = 0
    return m


def colour_body(model: mujoco.MjModel, geom_ids, delta, eps: float) -> mujoco.MjModel:
    """A copy of ``model`` whose geoms ``geom_ids`` are coloured by ``delta`` (one per geom).

    With ``"both"`` attacks pass each geom once with the delta to show (e.g. its length).
    Materials are cleared first: a textured material would hide ``geom_rgba``. The robot's geoms
    that MuJoCo would not draw are drawn (:func:`show_robot`).
    """
    m = copy.deepcopy(model)
    robot = robot_geoms(m)
    m.geom_rgba[robot] = NEUTRAL  # the whole robot grey, floor and world untouched
    m.geom_matid[robot] = -1
    for g, d in zip(geom_ids, np.asarray(delta, dtype=float), strict=True):
        w = float(np.clip(abs(d) / eps, 0.0, 1.0))
        m.geom_rgba[g] = (1 - w) * NEUTRAL + w * (BLUE if d > 0 else RED)
    return show_robot(m, geom_ids, copy_model=False)


def robot_box(model: mujoco.MjModel, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
    """``(low, high)``: the world-aligned box around the robot's geoms in ``data``'s pose (after
    ``mj_forward`` or a step); planes and height fields are left out."""
    ids = np.flatnonzero(robot_geoms(model))
    ids = ids[~np.isin(model.geom_type[ids], (mujoco.mjtGeom.mjGEOM_PLANE, mujoco.mjtGeom.mjGEOM_HFIELD))]
    if ids.size == 0:
        return np.zeros(3), np.zeros(3)
    aabb = model.geom_aabb[ids]  # per geom, in its frame: centre, half sizes
    rot = data.geom_xmat[ids].reshape(-1, 3, 3)
    centre = data.geom_xpos[ids] + np.einsum("gij,gj->gi", rot, aabb[:, :3])
    half = np.einsum("gij,gj->gi", np.abs(rot), aabb[:, 3:])
    return (centre - half).min(0), (centre + half).max(0)


class BodyCamera:
    """A free camera looking at the robot from its side (-y), framing the whole body.

    The framing comes from the robot's box (:func:`robot_box`): the camera looks at its centre from
    the distance at which the box, seen from ``azimuth`` and ``elevation``, fills ``fill`` of the
    picture's height or width (``aspect``: width / height), its near face no more than 90 %, so
    that a small quadruped fills the frame as a humanoid does. ``distance`` fixes the distance.
    """

    def __init__(
        self, distance: float | None = None, elevation: float = -12.0, azimuth: float = 110.0, fill: float = 0.75
    ):
        self.distance, self.elevation, self.azimuth, self.fill = distance, elevation, azimuth, fill

    def framing(self, model: mujoco.MjModel, data: mujoco.MjData, aspect: float = 1.0) -> tuple[np.ndarray, float]:
        """``(lookat, distance)`` framing the robot in ``data``'s pose."""
        low, high = robot_box(model, data)
        centre, half = (low + high) / 2, (high - low) / 2
        az, el = np.radians(self.azimuth), np.radians(self.elevation)
        forward = np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
        right = np.cross(forward, [0.0, 0.0, 1.0])
        right /= np.linalg.norm(right)
        up = np.cross(right, forward)
        corners = half * np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)])
        across, tall, deep = (np.abs(corners @ v).max() for v in (right, up, forward))
        tan = np.tan(np.radians(model.vis.global_.fovy) / 2)
        size = max(tall, across / aspect, 0.05)
        # the box's middle fills ``fill`` of the picture, its near face at most 90 %
        return centre, float(self.distance or max(size / (self.fill * tan), deep + size / (0.9 * tan)))

    def make(self, model: mujoco.MjModel, data: mujoco.MjData, aspect: float = 1.0) -> mujoco.MjvCamera:
        lookat, distance = self.framing(model, data, aspect)
        return self.camera(lookat, distance)

    def camera(self, lookat, distance: float) -> mujoco.MjvCamera:
        """The free camera at ``lookat`` from ``distance`` in this camera's direction."""
        cam = mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        cam.lookat[:] = lookat
        cam.distance = distance
        cam.elevation, cam.azimuth = self.elevation, self.azimuth
        return cam


def render_body(
    model: mujoco.MjModel,
    data: mujoco.MjData | None = None,
    *,
    width: int = 480,
    height: int = 480,
    camera: BodyCamera | None = None,
    lookat: np.ndarray | None = None,
) -> np.ndarray:
    """(height, width, 3) uint8 image of the body (at ``qpos0`` if no data), the robot drawn
    (:func:`show_robot`) and framed (:class:`BodyCamera`)."""
    model = show_robot(model)
    if data is None:
        data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    cam = (camera or BodyCamera()).make(model, data, width / height)
    if lookat is not None:
        cam.lookat[:] = lookat
    with mujoco.Renderer(model, height, width) as r:
        r.update_scene(data, camera=cam)
        return r.render().copy()


def side_by_side(
    images: list[np.ndarray],
    labels: list[str] | None = None,
    path: str | None = None,
    *,
    legend_eps: float | None = None,
    attack: str = "length",
) -> np.ndarray:
    """Concatenate images horizontally (with titles) and write a PNG.

    ``legend_eps``: add the colour scale of :func:`colour_body` under the images (red: shorter or
    thinner, grey: unchanged, blue: longer or thicker; full colour at ``|delta| = eps``).
    """
    from matplotlib.colors import LinearSegmentedColormap  # noqa: PLC0415 (plotting, after report.pyplot)

    plt = pyplot()
    extra = 0.9 if legend_eps else 0.0
    fig = plt.figure(figsize=(3.2 * len(images), 3.5 + extra))
    grid = fig.add_gridspec(2, len(images), height_ratios=[3.5, 0.12 if legend_eps else 1e-3], hspace=0.25)
    for k, (img, label) in enumerate(zip(images, labels or [""] * len(images), strict=True)):
        ax = fig.add_subplot(grid[0, k])
        ax.imshow(img)
        ax.set_title(label, fontsize=9)
        ax.axis("off")
    if legend_eps:
        cax = fig.add_subplot(grid[1, :])
        cmap = LinearSegmentedColormap.from_list("delta", [RED[:3], NEUTRAL[:3], BLUE[:3]])
        cax.imshow(np.linspace(0, 1, 256)[None, :], aspect="auto", cmap=cmap, extent=(-legend_eps, legend_eps, 0, 1))
        cax.set_yticks([])
        words = ("shorter", "longer") if attack == "length" else ("thinner", "thicker")
        if attack == "both":
            words = ("shorter / thinner", "longer / thicker")
        cax.set_xticks(
            [-legend_eps, 0, legend_eps], [f"{words[0]}, -{legend_eps:g}", "unchanged", f"{words[1]}, +{legend_eps:g}"]
        )
        cax.set_xlabel("delta of the part (colour intensity |delta| / eps)", fontsize=8)
        cax.tick_params(labelsize=8)
    else:
        fig.tight_layout()
    fig.canvas.draw()
    out = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
    if path:
        save_figure(fig, path, dpi=110, photo=True)
    plt.close(fig)
    return out


def filmstrip_figure(
    rows: list[list[np.ndarray]],
    labels: list[str],
    *,
    frames: int = 8,
    steps_per_frame: int = 1,
    first_step: int = 0,
    fell_at: list[int | None] | None = None,
    dt: float | None = None,
    legend_eps: float | None = None,
    attack: str = "length",
):
    """The figure of :func:`filmstrip` (open: the caller saves and closes it).

    Frame ``i`` of a row shows the state after ``first_step + i * steps_per_frame`` steps.
    ``fell_at``: per row, the step of its fall (:func:`record_episode`'s ``info["fell_at"]``) or
    None; the frames from that step on are drawn greyed and marked "fallen", the first of them
    titled with the time of the fall (in seconds with ``dt``, the control step). ``legend_eps``: a key under the strip
    of the colour code of :func:`colour_body` (grey unchanged, blue longer or thicker, red
    shorter or thinner; full colour at ``|delta| = eps``); the key also names the greyed frames.
    """
    from matplotlib.patches import Patch  # noqa: PLC0415 (plotting, after report.pyplot)

    plt = pyplot()
    fell_at = list(fell_at) if fell_at is not None else [None] * len(rows)
    if len(fell_at) != len(rows):
        raise ValueError(f"fell_at: one per row ({len(rows)}), got {len(fell_at)}")
    handles = []
    if legend_eps:
        words = {"length": ("longer", "shorter"), "thickness": ("thicker", "thinner")}.get(
            attack, ("longer / thicker", "shorter / thinner")
        )
        handles += [
            Patch(color=NEUTRAL[:3], label="grey: unchanged part (the nominal body is all grey)"),
            Patch(color=BLUE[:3], label=f"blue: {words[0]}, up to +{legend_eps:g} (paler: less)"),
            Patch(color=RED[:3], label=f"red: {words[1]}, up to -{legend_eps:g} (paler: less)"),
        ]
    if any(f is not None for f in fell_at):
        handles.append(Patch(facecolor="0.88", edgecolor="0.35", label='pale frame, "fallen": after the fall'))
    ncol = len(handles) if frames >= 8 else min(2, len(handles))  # the key fits the strip's width
    key_height = 0.22 * -(-len(handles) // ncol) + 0.15 if handles else 0.0
    fig, axes = plt.subplots(len(rows), frames, figsize=(1.6 * frames, 1.8 * len(rows) + key_height), squeeze=False)
    for r, (seq, label, fall) in enumerate(zip(rows, labels, fell_at, strict=True)):
        idx = np.linspace(0, len(seq) - 1, frames).round().astype(int)
        marked = False
        for c, i in enumerate(idx):
            ax = axes[r, c]
            step = first_step + int(i) * steps_per_frame
            after = fall is not None and step >= fall
            ax.imshow(_faded(seq[i]) if after else seq[i])
            if after:
                ax.text(0.5, 0.5, "fallen", transform=ax.transAxes, ha="center", va="center", fontsize=9,
                        color="0.25", fontweight="bold")  # fmt: skip
                if not marked:  # the first frame after the fall says when it came
                    when = f"t = {fall * dt:.2f} s (step {fall})" if dt else f"step {fall}"
                    ax.set_title(f"fell at {when}", fontsize=7, color="tab:red")
                    marked = True
            ax.set_xticks([])
            ax.set_yticks([])
            if c == 0:
                ax.set_ylabel(label, fontsize=8)
            if r == len(rows) - 1:
                ax.set_xlabel(f"step {step}" + (f" ({step * dt:.2f} s)" if dt else ""), fontsize=7)
    if handles:
        fig.legend(handles=handles, loc="lower center", ncol=ncol, fontsize=8, frameon=False)
        fig.tight_layout(rect=(0, key_height / (1.8 * len(rows) + key_height), 1, 1))
    else:
        fig.tight_layout()
    return fig


def filmstrip(
    rows: list[list[np.ndarray]], labels: list[str], path: str, *, frames: int = 8, steps_per_frame: int = 1, **key
) -> np.ndarray:
    """Evenly spaced frames of each animation, one row per animation (paper Figs. 3c, 5c, 7c),
    written to ``path``; returns the picture. ``key``: the falls and the colour key of
    :func:`filmstrip_figure` (``first_step``, ``fell_at``, ``dt``, ``legend_eps``, ``attack``)."""

    plt = pyplot()
    fig = filmstrip_figure(rows, labels, frames=frames, steps_per_frame=steps_per_frame, **key)
    save_figure(fig, path, dpi=100, photo=True)
    fig.canvas.draw()
    out = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
    plt.close(fig)
    return out


def _faded(image: np.ndarray) -> np.ndarray:
    """``image`` in pale grey: a frame after the fall."""
    grey = image[..., :3].astype(np.float64) @ np.array([0.299, 0.587, 0.114])
    return np.repeat((0.45 * grey + 0.55 * 255.0)[..., None], 3, axis=-1).round().astype(np.uint8)


def write_video(frames: list[np.ndarray], path: str, fps: int = 30) -> str:
    """MP4 (needs imageio-ffmpeg) or GIF, chosen by the file extension."""
    import imageio.v2 as imageio  # noqa: PLC0415 (rendering: video files only)

    if path.endswith(".gif"):
        imageio.mimsave(path, frames, duration=1000 / fps, loop=0)
    else:
        imageio.mimsave(path, frames, fps=fps, macro_block_size=1)
    return path


def side_parts(space) -> dict[str, list[int]]:
    """Geom ids of the parts named right / left (empty dict if the robot has no such pairs)."""
    sides: dict[str, list[int]] = {"right": [], "left": []}
    for part, name in zip(space.parts, space.names, strict=True):
        for side in sides:
            if name.startswith(side + " ") or f" {side} " in f" {name} ":
                sides[side].extend(part.all_geoms)
    return sides if sides["right"] and sides["left"] else {}


def body_views(space, delta, *, width: int = 360, height: int = 360) -> tuple[list[np.ndarray], list[str]]:
    """Pictures of the colour-coded body ``delta``: one per side (the other side's parts hidden) for
    robots with right / left parts, so that a planar walker's two legs do not cover each other."""
    model = colour_body(space.apply(delta), *part_colours(space, delta), space.eps)
    sides = side_parts(space)
    if not sides:
        return [render_body(model, width=width, height=height)], [""]
    images, labels = [], []
    for side, other in (("right", "left"), ("left", "right")):
        m = copy.deepcopy(model)
        m.geom_rgba[sides[other], 3] = 0.0  # hidden
        images.append(render_body(m, width=width, height=height))
        labels.append(f"{side} parts")
    return images, labels


def part_colours(space, delta) -> tuple[list[int], np.ndarray]:
    """(geom ids, delta per geom) to colour a body of ``space``: for ``"both"`` each geom shows
    its length delta when it has a length, else its thickness delta."""
    seen, ids, values = set(), [], []
    for part, d in zip(space.parts, np.asarray(delta, dtype=float), strict=True):
        for g in part.all_geoms:  # a mesh link: its visual and collision meshes
            if g not in seen:
                seen.add(g)
                ids.append(g)
                values.append(d)
    return ids, np.array(values)


def record_episode(
    robot: str,
    policy,
    delta,
    *,
    attack: str,
    eps: float,
    seed: int = 0,
    steps: int = 300,
    every: int = 2,
    width: int = 320,
    height: int = 240,
    colour: bool = True,
    progress=None,
) -> tuple[list[np.ndarray], dict]:
    """Frames of one episode of ``policy`` on the body ``delta`` (same seed: same noise).

    The episode runs on the :class:`~torchrl_abs.evaluation.Evaluator` (the same loop, reset
    noise and action noise as an attack's episode of that seed), for ``steps`` env steps even
    after a fall, so that the fall is seen; a frame is rendered every ``every`` steps, after the
    step (frame ``k`` shows the state after ``k * every + 1`` steps: :data:`FIRST_FRAME_STEP`).
    Returns ``(frames, info)`` with ``info["fell_at"]`` (the number of steps up to the first
    unhealthy state, or None: the env's own health rule, checked after every step),
    ``info["return"]`` (return up to that step or the end) and ``info["dt"]`` (seconds per step).
    ``progress(done, total)`` is called with the steps simulated.
    """

    ev = Evaluator(
        robot,
        policy,
        attack=attack,
        eps=eps,
        num_worlds=1,
        max_episode_steps=steps,
        num_threads=1,
        render_assets=True,
        terminate_when_unhealthy=False,
    )
    frames: list[np.ndarray] = []
    state = {"t": 0, "fell_at": None, "return": 0.0, "renderer": None, "model": None, "dt": None}
    cam = BodyCamera(distance=None)

    def on_step(env, td) -> None:
        t = state["t"]
        if state["fell_at"] is None:
            state["return"] += float(td["next", "reward"].reshape(-1)[0])
            if not env.healthy()[0] or bool(td["next", "terminated"].reshape(-1)[0]):
                state["fell_at"] = t + 1
        if state["dt"] is None:
            state["dt"] = float(env.worlds.models[0].opt.timestep * env.task.frame_skip)
        if t % every == 0:
            model = env.worlds.models[0]
            data = env.worlds.get_data(0)
            mujoco.mj_forward(model, data)
            if state["renderer"] is None:
                state["model"] = (
                    colour_body(model, *part_colours(env.space, delta), eps) if colour else show_robot(model)
                )
                state["renderer"] = mujoco.Renderer(state["model"], height, width)
                # framed once, on the first frame's pose: the camera follows the robot, its zoom stays
                state["lookat"], state["distance"] = cam.framing(model, data, width / height)
            low, high = robot_box(model, data)
            lookat = np.array([(low[0] + high[0]) / 2, (low[1] + high[1]) / 2, state["lookat"][2]])
            state["renderer"].update_scene(data, camera=cam.camera(lookat, state["distance"]))
            frames.append(state["renderer"].render().copy())
        state["t"] = t + 1
        if progress is not None:
            progress(state["t"], steps)

    try:
        d = torch.as_tensor(np.asarray(delta, dtype=np.float64)[None])
        ev.evaluate(d, 1, seeds=torch.tensor([[int(seed)]]), on_step=on_step)
    finally:
        if state["renderer"] is not None:
            state["renderer"].close()
        ev.close()
    return frames, {"fell_at": state["fell_at"], "return": state["return"], "dt": state["dt"]}


def compare_bodies(space, delta, path: str, *, names: tuple[str, str]) -> None:
    """``path``: the nominal body beside ``delta``, colour-coded with the scale under them (one
    view per side for robots with right and left parts); ``names`` label the two bodies."""
    images, labels = [], []
    for name, d in zip(names, (np.zeros(space.dim), np.asarray(delta, dtype=np.float64)), strict=True):
        views, sides = body_views(space, d)
        images += views
        labels += [f"{name}: {side}" if side else name for side in sides]
    side_by_side(images, labels, path, legend_eps=space.eps, attack=space.attack)


def render_attack(out: str, space, policy, delta, *, steps: int = 300, seed: int | None = None, progress=None) -> None:
    """An attack's pictures in ``out``: body.png (clean beside adversarial, colour-coded),
    filmstrip.png and walk.mp4 (clean and attacked body side by side, same policy and seed).

    ``progress(done, total)`` counts the simulated steps of both episodes.
    """

    seed = FINAL_SEED_BASE if seed is None else seed
    eps, attack = space.eps, space.attack
    delta = np.asarray(delta, dtype=np.float64)
    zero = np.zeros(space.dim)
    compare_bodies(space, delta, os.path.join(out, "body.png"), names=("clean", f"{attack} attack, eps {eps}"))
    every = 3
    kwargs = dict(attack=attack, eps=eps, seed=seed, steps=steps, every=every)
    done = [0, 0]

    def report(k):
        return (
            None if progress is None else (lambda n, _total: (done.__setitem__(k, n), progress(sum(done), 2 * steps)))
        )

    clean_frames, clean_info = record_episode(space.robot.name, policy, zero, progress=report(0), **kwargs)
    adv_frames, adv_info = record_episode(space.robot.name, policy, delta, progress=report(1), **kwargs)

    filmstrip(
        [clean_frames, adv_frames],
        ["nominal body", f"adversarial body\n({attack}, eps {eps:g})"],
        os.path.join(out, "filmstrip.png"),
        steps_per_frame=every,
        first_step=FIRST_FRAME_STEP,
        fell_at=[clean_info["fell_at"], adv_info["fell_at"]],
        dt=clean_info["dt"],
        legend_eps=eps,
        attack=attack,
    )
    both = [np.concatenate([a, b], axis=1) for a, b in zip(clean_frames, adv_frames, strict=True)]
    write_video(both, os.path.join(out, "walk.mp4"), fps=20)
