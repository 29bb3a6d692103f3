"""``torchrl-abs export RUN_FOLDER OUT.xml`` (torchrl_abs.morphology.export.export_run): a run's strongest
body as a standalone MJCF that reloads as the body the run reports, its nominal twin as the robot
itself; errors name the folder and what is missing, and write nothing."""

from __future__ import annotations

import json
import os
import shutil

import mujoco
import numpy as np
import pytest

TINY = dict(pop_size=5, generations=2, episodes=3, repeats=3, max_episode_steps=40, worlds=16, render=False)
#: what a body is made of, compared field by field
FIELDS = ("body_pos", "body_quat", "body_mass", "body_inertia", "body_ipos", "geom_pos", "geom_quat", "geom_size")


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """A finished tiny attack run on walker2d (thickness, eps 0.1: an untrained policy)."""
    import torch

    from torchrl_abs.attack import AttackConfig, run_attack
    from torchrl_abs.policies import PolicySpec, make_actor, save_policy

    root = tmp_path_factory.mktemp("export")
    torch.manual_seed(0)
    spec = PolicySpec(17, 6, (-1.0,) * 6, (1.0,) * 6)
    policy = save_policy(root / "walker.pt", make_actor(spec), spec, robot="walker2d")
    cfg = AttackConfig(robot="walker2d", policy=str(policy), attack="thickness", eps=0.1, **TINY)
    run_attack(cfg, out=root / "run")
    return root / "run"


def _same(a, b, fields=FIELDS, atol=1e-12):
    for f in fields:
        np.testing.assert_allclose(getattr(a, f), getattr(b, f), rtol=0, atol=atol, err_msg=f)


def test_the_exported_body_is_the_runs_strongest_body(run, tmp_path):
    from torchrl_abs.morphology import BodyShapeSpace
    from torchrl_abs.morphology.export import export_run
    from torchrl_abs.robots import get_robot

    result = json.loads((run / "result.json").read_text())
    done = export_run(run, tmp_path / "out" / "body.xml")
    assert done["delta"] == result["delta_best"] and done["which"] == "best" and done["notes"] == []
    assert "delta_best" in done["source"] and done["robot"] == "walker2d" and done["attack"] == "thickness"
    space = BodyShapeSpace("walker2d", "thickness", 0.1)
    assert max(abs(d) for d in done["delta"]) > 0  # a body that differs from the nominal one
    reloaded = mujoco.MjModel.from_xml_path(done["out"])
    _same(reloaded, space.apply(result["delta_best"]))
    # the radii the space reports for that body
    np.testing.assert_allclose(
        space.measure(reloaded), space.nominal * (1 + np.asarray(result["delta_best"])), atol=1e-12
    )
    # delta = 0: the robot's own MJCF, as MuJoCo compiles it
    nominal = export_run(run, tmp_path / "nominal.xml", which="nominal")
    assert nominal["delta"] == [0.0] * space.dim
    _same(
        mujoco.MjModel.from_xml_path(nominal["out"]),
        mujoco.MjModel.from_xml_path(get_robot("walker2d").resolve_xml_path()),
    )


def test_existing_files_are_kept_unless_forced(run, tmp_path):
    from torchrl_abs.morphology.export import export_run

    out = tmp_path / "body.xml"
    out.write_text("mine")
    with pytest.raises(ValueError, match=r"body.xml exists: pass force=True \(--force\) to overwrite it"):
        export_run(run, out)
    assert out.read_text() == "mine"
    export_run(run, out, force=True)
    assert mujoco.MjModel.from_xml_path(str(out)).nbody > 1
    with pytest.raises(ValueError, match=r"is a folder: name the \.xml file"):
        export_run(run, tmp_path)
    with pytest.raises(ValueError, match="which must be one of"):
        export_run(run, tmp_path / "x.xml", which="worst")


def _copy(run, dst, drop=(), edit=None):
    shutil.copytree(run, dst)
    for name in drop:
        os.remove(dst / name)
    if edit is not None:
        result = json.loads((dst / "result.json").read_text())
        edit(result)
        (dst / "result.json").write_text(json.dumps(result))
    return dst


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda run, t: t / "nothere", r"run folder .*nothere does not exist"),
        (lambda run, t: _copy(run, t / "r", drop=["result.json"]), r"attack run .*/r has not finished: no result.json"),
        (lambda run, t: _copy(run, t / "r", drop=["config.json"]), r"attack run .*/r: no config.json"),
        (
            lambda run, t: _copy(run, t / "r", edit=lambda r: r.update(delta_best=r["delta_best"][:3])),
            r"its delta has 3 components, the thickness space of 'walker2d' at eps 0.1 has 7",
        ),
        (
            lambda run, t: _copy(run, t / "r", edit=lambda r: r.update(delta_best=[0.5] * 7)),
            r"its delta does not build a body: delta must satisfy \|delta\| <= eps = 0.1",
        ),
        (
            lambda run, t: (t / "empty").mkdir() or t / "empty",
            "is neither an attack run folder nor a robustness folder",
        ),
    ],
    ids=["missing", "unfinished", "no-config", "short-delta", "outside-the-box", "empty"],
)
def test_errors_name_the_folder_and_write_nothing(run, tmp_path, make, message):
    from torchrl_abs.morphology.export import export_run

    folder = make(run, tmp_path)
    out = tmp_path / "out" / "body.xml"
    with pytest.raises(ValueError, match=message):
        export_run(folder, out)
    assert not (tmp_path / "out").exists()


def _card(run, folder, policy, eps, delta, attack="thickness"):
    """A robustness card of ``policy`` (its strongest body ``delta``) with its attack run beside it."""
    where = folder / policy
    shutil.copytree(run, where / f"{attack}-eps{eps:g}")
    card = {
        "robot": "walker2d",
        "attack": attack,
        "eps": eps,
        "strongest": {"source": "the worst vertex", "delta": delta},
    }
    (where / f"card-{attack}-eps{eps:g}.json").write_text(json.dumps(card))
    return where / f"card-{attack}-eps{eps:g}.json"


def test_a_robustness_cards_strongest_body(run, tmp_path):
    from torchrl_abs.morphology import BodyShapeSpace
    from torchrl_abs.morphology.export import export_run

    cards = tmp_path / "cards"
    signs = np.array([1, -1, 1, -1, 1, -1, 1])
    _card(run, cards, "vanilla", 0.1, (0.1 * signs).tolist())
    _card(run, cards, "robust", 0.1, (-0.1 * signs).tolist())
    with pytest.raises(
        ValueError, match=r"it holds 2 cards; choose one with card / --card: \['robust@0.1', 'vanilla@0.1'\]"
    ):
        export_run(cards, tmp_path / "a.xml")
    with pytest.raises(ValueError, match=r"card='vanilla@0.05' matches 0 of its cards"):
        export_run(cards, tmp_path / "a.xml", card="vanilla@0.05")
    space = BodyShapeSpace("walker2d", "thickness", 0.1)
    for source, kw in (
        (cards, {"card": "robust@0.1"}),
        (cards / "robust", {}),
        (cards / "robust" / "card-thickness-eps0.1.json", {}),
    ):
        done = export_run(source, tmp_path / "b.xml", force=True, **kw)
        assert done["delta"] == (-0.1 * signs).tolist() and "the worst vertex" in done["source"]
        _same(mujoco.MjModel.from_xml_path(done["out"]), space.apply(-0.1 * signs))
    shutil.rmtree(cards / "vanilla" / "thickness-eps0.1")
    with pytest.raises(ValueError, match=r"its attack run .*thickness-eps0.1 has no config.json"):
        export_run(cards / "vanilla", tmp_path / "c.xml")


def test_the_command_line(run, tmp_path, capsys):
    from torchrl_abs.cli.main import main

    out = tmp_path / "body.xml"
    assert main(["export", str(run), str(out)]) == 0
    said = capsys.readouterr().out
    assert "walker2d thickness eps 0.1: the attack's strongest body" in said and str(out) in said
    assert main(["export", str(run), str(out)]) == 2
    assert "exists: pass force=True (--force)" in capsys.readouterr().err
    assert main(["export", str(run), str(out), "--force", "--which", "nominal"]) == 0
    assert main(["export", str(tmp_path / "none"), str(tmp_path / "x.xml")]) == 2
    assert "does not exist" in capsys.readouterr().err and not (tmp_path / "x.xml").exists()


@pytest.mark.slow  # minutes of the fast tier (#48): CI runs it in the slow tier
def test_a_mesh_robot_with_its_stand_in(unitree_root, tmp_path):
    """The G1 (mesh links, a tilted thigh whose mapped vertices are written inline, the stand-in for the
    snapshot's missing torso mesh): the exported scene loads alone and is the body bit for bit."""
    from torchrl_abs.mjcf import missing_meshes
    from torchrl_abs.morphology import BodyShapeSpace
    from torchrl_abs.morphology.export import export_run
    from torchrl_abs.robots.unitree import unitree_paths

    paths = unitree_paths(unitree_root, "g1")
    drop = "drop" if missing_meshes(mujoco.MjSpec.from_file(paths["xml"])) else "error"
    run = tmp_path / "g1-run"
    run.mkdir()
    config = {"robot": "g1", "asset_root": unitree_root, "missing_meshes": drop, "attack": "length", "eps": 0.05}
    (run / "config.json").write_text(json.dumps(config))
    delta = [0.05, -0.05, 0.03, 0.05]
    (run / "result.json").write_text(json.dumps({"attack": "length", "eps": 0.05, "delta_best": delta}))
    done = export_run(run, tmp_path / "out" / "g1.xml")
    assert done["files"] and all((tmp_path / "out" / "meshes" / f).is_file() for f in done["files"])
    assert bool(done["notes"]) == (drop == "drop")  # the stand-in is said
    space = BodyShapeSpace("g1", "length", 0.05)
    reloaded = mujoco.MjModel.from_xml_path(done["out"])
    for f in (*FIELDS, "mesh_vert"):
        np.testing.assert_array_equal(getattr(reloaded, f), getattr(space.apply(delta), f), err_msg=f)
    with pytest.raises(ValueError, match=r"cannot be rebuilt: asset_root .* is not a folder"):
        export_run(run, tmp_path / "elsewhere.xml", asset_root=tmp_path / "no-clone")
    assert not (tmp_path / "elsewhere.xml").exists()
