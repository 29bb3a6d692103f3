"""Pictures, animations, the eps sweep and the diagnostics."""

from __future__ import annotations

import copy
import json
import os
from types import SimpleNamespace

import imageio.v3 as iio
import numpy as np
import pytest
import torch

from torchrl_abs.morphology import BodyShapeSpace, asymmetry, com_shift, paired_parts
from torchrl_abs.policies import PolicySpec, make_actor, save_policy

viz = pytest.importorskip("torchrl_abs.viz")
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _gl_or_skip():
    try:
        viz.check_rendering()
    except RuntimeError as e:
        pytest.skip(str(e))


def _blue_red(img):
    r, g, b = (img[..., k].astype(int) for k in range(3))
    return int(((b - r > 80) & (b - g > 60)).sum()), int(((r - b > 80) & (r - g > 60)).sum())


def test_lengthened_part_is_blue_and_shortened_part_red():
    _gl_or_skip()
    space = BodyShapeSpace("walker2d", "length", eps=0.1)
    clean = viz.render_body(viz.colour_body(space.apply(np.zeros(7)), *viz.part_colours(space, np.zeros(7)), 0.1))
    assert _blue_red(clean) == (0, 0)  # nothing perturbed: all grey
    longer = np.zeros(7)
    longer[0] = 0.1  # torso longer: blue
    img = viz.render_body(viz.colour_body(space.apply(longer), *viz.part_colours(space, longer), 0.1))
    blue, red = _blue_red(img)
    assert blue > 200 and red == 0
    shorter = -longer
    blue, red = _blue_red(
        viz.render_body(viz.colour_body(space.apply(shorter), *viz.part_colours(space, shorter), 0.1))
    )
    assert red > 200 and blue == 0


def test_colour_intensity_follows_delta_over_eps():
    space = BodyShapeSpace("walker2d", "thickness", eps=0.1)
    d = np.array([0.1, 0.05, 0.0, -0.05, -0.1, 0.0, 0.0])
    m = viz.colour_body(space.apply(d), *viz.part_colours(space, d), 0.1)
    ids = [p.geom_id for p in space.parts]
    np.testing.assert_allclose(m.geom_rgba[ids[0]], viz.BLUE)
    np.testing.assert_allclose(m.geom_rgba[ids[1]], 0.5 * viz.NEUTRAL + 0.5 * viz.BLUE)
    np.testing.assert_allclose(m.geom_rgba[ids[2]], viz.NEUTRAL)
    np.testing.assert_allclose(m.geom_rgba[ids[4]], viz.RED)
    assert (m.geom_matid[ids] == -1).all()


def test_animation_has_the_expected_frames(tmp_path):
    _gl_or_skip()
    import imageio.v3 as iio

    torch.manual_seed(0)
    policy = make_actor(PolicySpec(17, 6, (-1.0,) * 6, (1.0,) * 6))
    policy.robot = "walker2d"
    frames, info = viz.record_episode(
        "walker2d", policy, np.zeros(7), attack="length", eps=0.05, steps=20, every=2, width=64, height=48
    )
    assert len(frames) == 10 and frames[0].shape == (48, 64, 3)
    assert info["fell_at"] is None or 1 <= info["fell_at"] <= 20
    assert info["dt"] == pytest.approx(0.002 * 4)  # Walker2d: 2 ms physics steps, frame skip 4
    viz.write_video(frames, str(tmp_path / "a.gif"), fps=10)
    viz.write_video(frames, str(tmp_path / "a.mp4"), fps=10)
    assert iio.imread(tmp_path / "a.gif").shape[0] == 10
    assert (tmp_path / "a.mp4").stat().st_size > 1000
    strip = viz.filmstrip([frames, frames], ["a", "b"], str(tmp_path / "s.png"), frames=5)
    assert strip.ndim == 3 and (tmp_path / "s.png").is_file()


def test_missing_gl_gives_the_fix(monkeypatch, tmp_path, capsys):
    import mujoco

    def broken(*args, **kwargs):
        raise OSError("libEGL.so.1: cannot open shared object file")

    monkeypatch.setattr(mujoco, "Renderer", broken)
    with pytest.raises(RuntimeError, match="MUJOCO_GL=egl"):
        viz.check_rendering()
    from torchrl_abs.cli import attack as recipe

    pspec = PolicySpec(17, 6, (-1.0,) * 6, (1.0,) * 6)
    policy = save_policy(tmp_path / "p.pt", make_actor(pspec), pspec, robot="walker2d")
    out = tmp_path / "run"
    assert recipe.main(["--policy", str(policy), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "libosmesa6" in err and "--no-render" in err and not out.exists()


def test_paired_parts_and_asymmetry_index():
    names = BodyShapeSpace("walker2d", "length").names
    pairs = paired_parts(names)
    assert [(names[a], names[b]) for a, b in pairs] == [
        ("right thigh", "left thigh"),
        ("right leg", "left leg"),
        ("right foot", "left foot"),
    ]
    eps = 0.05
    assert asymmetry(names, np.zeros(7), eps)["index"] == 0.0
    opposite = np.array([0, eps, eps, eps, -eps, -eps, -eps])
    assert asymmetry(names, opposite, eps)["index"] == pytest.approx(1.0)
    assert asymmetry(names, opposite, eps)["pairs"]["right thigh - left thigh"] == pytest.approx(10.0)
    ant = BodyShapeSpace("ant", "thickness").names
    assert len(paired_parts(ant)) == 6
    assert len(paired_parts(BodyShapeSpace("humanoid", "both").names)) == 10


def test_com_shift_follows_a_heavier_part():
    space = BodyShapeSpace("walker2d", "thickness", eps=0.1)
    d = np.zeros(7)
    d[space.names.index("right foot")] = 0.1  # a heavier foot: the COM moves down and forward
    diag = com_shift(space.apply(np.zeros(7)), space.apply(d))
    assert diag["shift_m"][2] < 0 and diag["shift_m"][0] > 0
    assert diag["mass_perturbed_kg"] > diag["mass_clean_kg"]
    same = com_shift(space.apply(np.zeros(7)), space.apply(np.zeros(7)))
    assert same["shift_m"] == [0.0, 0.0, 0.0]


def test_sweep_reuses_finished_runs_only_when_their_settings_match(tmp_path, monkeypatch, capsys):
    from torchrl_abs.cli import sweep

    pspec = PolicySpec(17, 6, (-1.0,) * 6, (1.0,) * 6)
    torch.manual_seed(0)
    policy = save_policy(tmp_path / "p.pt", make_actor(pspec), pspec, robot="walker2d")
    out = tmp_path / "sweep"
    tiny = ["--policy", str(policy), "--pop-size", "4", "--generations", "1", "--episodes", "2", "--repeats", "2"]
    tiny += ["--max-episode-steps", "30", "--worlds", "8"]
    argv = ["--robot", "walker2d", "--eps", "0", "0.05", "--out", str(out), "--no-render", *tiny]
    assert sweep.main(argv) == 0
    rows = (out / "sweep.csv").read_text().splitlines()
    assert len(rows) == 1 + 4 and (out / "sweep.png").is_file()
    stamps = {p: os.path.getmtime(out / p / "result.json") for p in ("length-eps0.05", "thickness-eps0.05")}
    from torchrl_abs.attack import run as attack_run  # where run_or_reuse finds run_attack

    calls = []
    original = attack_run.run_attack

    def counting(*a, **k):
        calls.append(a)
        return original(*a, **k)

    monkeypatch.setattr(attack_run, "run_attack", counting)
    assert sweep.main(argv) == 0
    assert calls == []  # nothing recomputed
    assert stamps == {p: os.path.getmtime(out / p / "result.json") for p in stamps}
    clean = [r for r in rows[1:] if r.split(",")[1] == "0.0"]
    assert len(clean) == 2 and clean[0].split(",")[2] == clean[1].split(",")[2]
    result = json.loads((out / "length-eps0.05" / "result.json").read_text())
    assert "asymmetry" in result["diagnostics"] and "center_of_mass" in result["diagnostics"]
    capsys.readouterr()
    # other settings than the finished runs': refused, naming the difference, nothing recomputed
    other = [a if a != "1" else "2" for a in argv]  # --generations 2
    assert sweep.main(other) == 2
    assert "generations: 1 -> 2" in capsys.readouterr().err
    assert sweep.main([*argv, "--seed", "3"]) == 2
    assert "seed: 0 -> 3" in capsys.readouterr().err
    # the policy file replaced by another one: the finished runs are no longer reused
    torch.manual_seed(1)
    save_policy(tmp_path / "p.pt", make_actor(pspec), pspec, robot="walker2d")
    assert sweep.main(argv) == 2
    assert "not the file this run started with" in capsys.readouterr().err
    assert calls == []


def test_body_picture_shows_left_and_right_parts_apart_with_a_legend(tmp_path):
    _gl_or_skip()
    space = BodyShapeSpace("walker2d", "length", 0.05)
    delta = np.array([0.05 if n.startswith("right") else -0.05 if n.startswith("left") else 0.0 for n in space.names])
    images, labels = viz.body_views(space, delta, width=96, height=96)
    assert labels == ["right parts", "left parts"]

    def share(img, colour):  # pixels close to a pure colour of the scale
        return float((np.abs(img.astype(float) / 255 - colour[:3]).max(-1) < 0.25).mean())

    right, left = images
    assert share(right, viz.BLUE) > 0.002 and share(right, viz.RED) < 0.0005  # the longer right leg only
    assert share(left, viz.RED) > 0.002 and share(left, viz.BLUE) < 0.0005  # the shorter left leg only
    out = viz.side_by_side(images, labels, str(tmp_path / "body.png"), legend_eps=0.05)
    assert (tmp_path / "body.png").stat().st_size > 1000 and out.shape[0] > 96


def test_the_card_picture_shows_the_nominal_beside_the_strongest_body(tmp_path):
    from torchrl_abs.card import body_picture
    from torchrl_abs.morphology import BodyShapeSpace

    space = BodyShapeSpace("walker2d", "length", 0.05)
    path, why = body_picture(space, [0.05, -0.05, 0.05, -0.05, 0.05, -0.05, 0.05], str(tmp_path / "body.png"))
    assert why is None and path == str(tmp_path / "body.png")
    img = iio.imread(path)[..., :3].astype(float) / 255
    views = img[: int(0.75 * img.shape[0])]  # the bodies, above the colour scale

    def share(part, colour):  # pixels close to a pure colour of the scale
        return float((np.abs(part - colour[:3]).max(-1) < 0.25).mean())

    nominal, strongest = views[:, : img.shape[1] // 2], views[:, img.shape[1] // 2 :]
    assert share(nominal, viz.RED) < 1e-4 and share(nominal, viz.BLUE) < 1e-4  # the nominal body: no part changed
    assert share(strongest, viz.RED) > 3e-4 and share(strongest, viz.BLUE) > 3e-4  # shorter and longer parts


def test_the_sweep_runs_physical_families_and_latency(tmp_path):
    from torchrl_abs.cli import sweep

    out = tmp_path / "physics"
    tiny = ["--pop-size", "4", "--generations", "1", "--episodes", "1", "--repeats", "2", "--max-episode-steps", "30"]
    argv = ["--attacks", "mass", "friction=0.5,latency=2", "--eps", "0", "0.1", "--out", str(out), "--no-render", *tiny]
    assert sweep.main(argv) == 0
    rows = (out / "sweep.csv").read_text().splitlines()
    assert rows[0].startswith("attack,eps") and len(rows) == 1 + 4
    result = json.loads((out / "friction=0.5,latency=2-eps0.1" / "result.json").read_text())
    assert [p["family"] for p in result["parameters"]][-2:] == ["friction", "latency"]
    assert (out / "sweep.png").is_file()


# ---------------------------------------------------------------- the keys of the pictures
def _strip_rows(n=20):
    """Two rows of n coloured frames (no rendering needed): a red-blue gradient, not grey."""
    frame = np.zeros((12, 16, 3), np.uint8)
    frame[..., 0] = np.linspace(40, 250, 16, dtype=np.uint8)
    frame[..., 2] = 200
    return [[frame.copy() for _ in range(n)] for _ in range(2)]


def _texts(fig):
    from matplotlib.text import Text

    return [t.get_text() for t in fig.findobj(Text)]


def _grey(img):
    return bool((img[..., 0] == img[..., 1]).all() and (img[..., 1] == img[..., 2]).all())


def test_the_filmstrip_greys_the_frames_after_the_fall_and_explains_its_colours():
    rows = _strip_rows()
    # 20 frames every 2 steps, the first after step 1: frames 0, 5, 10, 14, 19 show steps 1, 11, 21, 29, 39
    fig = viz.filmstrip_figure(
        rows, ["nominal body", "adversarial body"], frames=5, steps_per_frame=2, first_step=1,
        fell_at=[None, 11], dt=0.008, legend_eps=0.05, attack="length",
    )  # fmt: skip
    try:
        axes = np.array(fig.axes[:10]).reshape(2, 5)
        assert [ax.get_xlabel() for ax in axes[1]] == [
            f"step {s} ({s * 0.008:.2f} s)" for s in (1, 11, 21, 29, 39)
        ]  # fmt: skip
        # the nominal body never fell: every frame as recorded; the adversarial one from step 11 on greyed
        assert [_grey(ax.images[0].get_array()) for ax in axes[0]] == [False] * 5
        assert [_grey(ax.images[0].get_array()) for ax in axes[1]] == [False, True, True, True, True]
        assert [any(t.get_text() == "fallen" for t in ax.texts) for ax in axes[1]] == [False] + [True] * 4
        assert not any(ax.texts for ax in axes[0])
        assert axes[1, 1].get_title() == "fell at t = 0.09 s (step 11)" and axes[1, 2].get_title() == ""
        # the key: what the colours of the parts mean, and what the pale frames are
        legend = [t.get_text() for t in fig.legends[0].get_texts()]
        assert legend == [
            "grey: unchanged part (the nominal body is all grey)",
            "blue: longer, up to +0.05 (paler: less)",
            "red: shorter, up to -0.05 (paler: less)",
            'pale frame, "fallen": after the fall',
        ]
        assert [ax.get_ylabel() for ax in axes[:, 0]] == ["nominal body", "adversarial body"]
    finally:
        viz.pyplot().close(fig)
    # no fall and no colour key asked: no legend, no greyed frame
    fig = viz.filmstrip_figure(rows, ["a", "b"], frames=4)
    try:
        assert not fig.legends and not any(_grey(ax.images[0].get_array()) for ax in fig.axes)
        assert "fallen" not in _texts(fig)
    finally:
        viz.pyplot().close(fig)
    thick = viz.filmstrip_figure(rows, ["a", "b"], frames=4, legend_eps=0.1, attack="thickness")
    assert "blue: thicker, up to +0.1 (paler: less)" in [t.get_text() for t in thick.legends[0].get_texts()]
    viz.pyplot().close(thick)
    with pytest.raises(ValueError, match="fell_at: one per row"):
        viz.filmstrip_figure(rows, ["a", "b"], fell_at=[3])


def test_the_attack_filmstrip_gets_the_falls_and_the_key(tmp_path, monkeypatch):
    """render_attack hands the recorded falls, the control step and the colour code to the filmstrip."""
    space = BodyShapeSpace("walker2d", "length", 0.05)
    falls = {0: None, 1: 31}
    calls = []

    def record(robot, policy, delta, **kwargs):
        k = int(np.any(delta))
        return _strip_rows(4)[0], {"fell_at": falls[k], "return": 1.0, "dt": 0.008}

    monkeypatch.setattr(viz, "record_episode", record)
    monkeypatch.setattr(viz, "compare_bodies", lambda *a, **k: None)
    monkeypatch.setattr(viz, "write_video", lambda *a, **k: None)
    monkeypatch.setattr(viz, "filmstrip", lambda rows, labels, path, **kw: calls.append((labels, path, kw)))
    viz.render_attack(str(tmp_path), space, None, np.full(7, 0.05), steps=12)
    ((labels, path, kw),) = calls
    assert labels == ["nominal body", "adversarial body\n(length, eps 0.05)"] and path.endswith("filmstrip.png")
    assert kw == {
        "steps_per_frame": 3, "first_step": viz.FIRST_FRAME_STEP, "fell_at": [None, 31], "dt": 0.008,
        "legend_eps": 0.05, "attack": "length",
    }  # fmt: skip


def _corners_history(generations=6):
    """history.csv of a corners run: the vertex stage (generation -1), DE's initial population (0),
    then its generations."""
    rows = [{"stage": "vertices", "generation": -1, "best": 300.0, "mean": 900.0, "std": 200.0}]
    for g in range(generations + 1):
        rows.append({"stage": "search", "generation": g, "best": 250.0 - g, "mean": 600.0 - g, "std": 50.0})
    return rows


def test_the_fitness_plot_names_the_vertex_stage_and_how_the_budget_went():
    from torchrl_abs.report import fitness_figure

    fig = fitness_figure(_corners_history(6), title="walker2d", clean=1000.0, generations=10, vertices=(128, 2))
    try:
        ax = fig.axes[0]
        fig.canvas.draw()
        ticks = [t.get_text() for t in ax.get_xticklabels()]
        assert ticks == ["vertex\nstage", *map(str, range(7))]  # every round the budget ran, no "-1"
        assert ax.get_xlabel() == "generation (0: DE's initial population)"
        assert ax.get_title() == (
            "walker2d\nvertex stage (128 bodies x 2 episodes) + initial population + 6 generations:\n"
            "the episode budget of 10 generations of Algorithm 1"
        )
        assert list(ax.lines[0].get_xdata()) == list(range(-1, 7))
    finally:
        viz.pyplot().close(fig)
    race = fitness_figure(_corners_history(5), title="w", generations=10, vertices=(128, (1, 2, 4, 8, 16), 8))
    try:
        assert (
            race.axes[0]
            .get_title()
            .startswith(
                "w\nvertex race (128 bodies, halved to 8: 1+2+4+8+16 episodes) + initial population + 5 generations"
            )
        )
    finally:
        viz.pyplot().close(race)
    # Algorithm 1 alone (no stage column): the generations it was given, no note
    paper = [{k: v for k, v in row.items() if k != "stage"} for row in _corners_history(3)[1:]]
    fig = fitness_figure(paper, title="walker2d", generations=3)
    try:
        fig.canvas.draw()
        assert [t.get_text() for t in fig.axes[0].get_xticklabels()] == ["0", "1", "2", "3"]
        assert fig.axes[0].get_title() == "walker2d"
    finally:
        viz.pyplot().close(fig)


def test_the_fitness_plot_of_a_run_says_what_its_plan_spent(tmp_path, monkeypatch):
    """The quick preset on the Walker2d: the vertex stage takes its share of the budget of 10
    generations and DE runs the rest (5, by design, not a lost generation); the run's
    fitness.png is told both."""
    from torchrl_abs.attack import AttackConfig
    from torchrl_abs.attack import run as attack_run

    cfg = AttackConfig(robot="walker2d", preset="quick").resolved().replace(render=False)
    plan = cfg.plan(7)
    assert (cfg.generations, plan.generations, plan.vertices, plan.vertex_episodes) == (10, 5, 128, 1)
    assert plan.race == ((128, 1), (64, 2), (32, 4), (16, 8), (8, 16))
    seen = {}
    monkeypatch.setattr(attack_run, "plot_fitness", lambda path, history, **kw: seen.update(kw, path=path))

    class Folder:
        root = str(tmp_path)

        def path(self, name):
            return str(tmp_path / name)

    reward = {"mean": 1.0, "ci95": [1.0, 1.0], "fall_rate": 0.0}
    result = SimpleNamespace(
        delta_best=np.zeros(7), clean_reward=reward, attacked_reward=reward, random_reward=reward,
        diagnostics={
            "asymmetry": {"index": None, "pairs": {}},
            "center_of_mass": {"shift_m": [0.0, 0.0, 0.0], "mass_clean_kg": 1.0, "mass_perturbed_kg": 1.0},
        },
        reduction_percent=0.0, selection=None, robot_stand_ins=[], to_dict=dict,
    )  # fmt: skip
    space = BodyShapeSpace("walker2d", "length", cfg.eps)
    attack_run._write_run_folder(Folder(), cfg, space, None, result, _corners_history(5), None)
    assert seen["generations"] == 10 and seen["path"].endswith("fitness.png")
    assert seen["vertices"] == (128, (1, 2, 4, 8, 16), 8)  # the race: 128 vertices halved to 8


# ---------------------------------------------------------------- robots drawn and framed
def _small_quadruped(scale=1.0, group=3, visual=False):
    """A 0.3 m quadruped whose geoms are all in geom group ``group`` (MuJoCo draws 0-2 only), as
    MuJoCo Playground's scenes stripped of their visual meshes; ``visual``: the trunk also has a
    drawn (group 1) box, as a link with a visual and a collision geom."""
    import mujoco

    s = scale
    legs = "".join(
        f"""<body name="{name}" pos="{x * s} {y * s} 0"><joint type="hinge" axis="0 1 0"/>
              <geom name="{name}" type="capsule" fromto="0 0 0 0 0 {-0.26 * s}" size="{0.015 * s}" group="{group}"/>
            </body>"""
        for name, x, y in (("fr", 0.15, -0.06), ("fl", 0.15, 0.06), ("rr", -0.15, -0.06), ("rl", -0.15, 0.06))
    )
    box = f"{0.17 * s} {0.06 * s} {0.045 * s}"
    extra = f'<geom name="trunk_visual" type="box" size="{box}" group="1"/>' if visual else ""
    xml = f"""<mujoco><worldbody>
        <light pos="0 0 3" dir="0 0 -1" directional="true"/>
        <geom name="floor" type="plane" size="5 5 .1" rgba=".9 .9 .9 1"/>
        <body name="trunk" pos="0 0 {0.3 * s}"><freejoint/>
          <geom name="trunk" type="box" size="{0.16 * s} {0.05 * s} {0.04 * s}" group="{group}"/>{extra}{legs}
        </body>
        <body name="terrain_block" pos="2 2 0"><geom type="box" size=".1 .1 .1"/></body>
      </worldbody></mujoco>"""
    return mujoco.MjModel.from_xml_string(xml)


def _robot_pixels(model, **kw):
    """Pixels of the render of ``model`` that differ from the same render with its robot transparent
    (the same camera: the robot's box is the same)."""
    empty = copy.deepcopy(model)
    empty.geom_rgba[viz.robot_geoms(empty), 3] = 0.0
    img, floor = viz.render_body(model, **kw), viz.render_body(empty, **kw)
    return np.abs(img.astype(int) - floor.astype(int)).max(-1) > 30


def test_a_robot_in_a_hidden_geom_group_is_drawn_coloured_and_framed():
    """MuJoCo Playground's Go1 (every geom in group 3) rendered as an empty floor: the robot's
    hidden groups are drawn, its parts in their colours, and a 0.3 m robot fills the frame."""
    import mujoco

    _gl_or_skip()
    model = _small_quadruped()
    robot = viz.robot_geoms(model)
    assert robot.sum() == 5 and not robot[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor")]
    assert model.body_weldid[model.geom_bodyid[~robot]].max() == 0  # the floor and the static block are not the robot
    mask = _robot_pixels(model, width=120, height=120)
    assert mask.mean() > 0.03  # the robot is there (before: an empty floor)
    rows, cols = np.flatnonzero(mask.any(1)), np.flatnonzero(mask.any(0))
    assert max(rows[-1] - rows[0], cols[-1] - cols[0]) > 0.6 * 120  # and fills the frame
    assert (model.geom_group[robot] == 3).all()  # the caller's model is left as it was
    # the parts in their colours: a longer front right leg blue, a shorter rear left leg red
    ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, n) for n in ("fr", "rl")]
    blue, red = _blue_red(viz.render_body(viz.colour_body(model, ids, [0.05, -0.05], 0.05), width=120, height=120))
    assert blue > 20 and red > 20
    # the same robot five times bigger: framed from five times as far, the same picture's share
    small, big = (viz.BodyCamera().framing(m, _data(m)) for m in (model, _small_quadruped(5.0)))
    assert big[1] == pytest.approx(5 * small[1], rel=1e-6) and big[0] == pytest.approx(5 * small[0], abs=1e-9)


def _data(model):
    import mujoco

    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return data


def test_drawn_robots_keep_their_groups_and_a_hidden_part_is_shown_once():
    """A body with a drawn geom keeps its hidden (collision) geoms hidden: no second copy; a
    robot in the default groups is rendered from the model unchanged; a part whose geoms are all
    hidden is drawn even on a body that has a drawn geom."""
    import mujoco

    drawn = _small_quadruped(group=0)
    assert viz.show_robot(drawn) is drawn
    model = _small_quadruped(visual=True)
    trunk, visual = (mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, n) for n in ("trunk", "trunk_visual"))
    shown = viz.show_robot(model)
    assert shown is not model and shown.geom_group[trunk] == 3 and shown.geom_group[visual] == 1  # once
    legs = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, n) for n in ("fr", "fl", "rr", "rl")]
    assert (shown.geom_group[legs] == 0).all()  # the legs have no other geom: drawn
    coloured = viz.colour_body(model, [trunk], [0.05], 0.05)  # the attacked part: the hidden trunk box
    assert coloured.geom_group[trunk] == 0 and coloured.geom_group[visual] == 1
