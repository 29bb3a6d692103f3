"""The Unitree H1, H1-2 and G1 and their pretrained policies (unitreerobotics/unitree_rl_gym), run by the
batched env exactly as upstream's deploy script runs them in plain MuJoCo (what only the H1 has, its
reset-noise episodes and the published body: tests/test_h1.py).
Skipped without the assets.

The workplace's G1 lacks one file (its torso mesh): the G1 then runs with the documented stand-in
(``missing_meshes="drop"``), and upstream's loop runs on upstream's MJCF with the same two geoms
cut out of its text, not through this package. With a complete clone both run the complete robot.
"""

from __future__ import annotations

import glob
import importlib.util
import json
import os
import re

import mujoco
import numpy as np
import pytest
import torch
from upstream_deploy import upstream_loop

from torchrl_abs.envs import MultiBodyEnv
from torchrl_abs.mjcf import missing_meshes
from torchrl_abs.morphology import BodyShapeSpace
from torchrl_abs.policies.adapters import load_torchscript
from torchrl_abs.robots import get_robot
from torchrl_abs.robots.unitree import UNITREE_ROBOTS, register_unitree, unitree_paths, unitree_task_settings

ROBOTS = ("h1", "h1-2", "g1")
#: per robot: joints, nominal thigh and shin lengths (m), base height (m)
EXPECTED = {"h1": (10, 0.4, 0.4, 1.05), "h1-2": (12, 0.4, 0.4, 1.03), "g1": (12, 0.193858, 0.30001, 0.793)}


def _incomplete(paths) -> list[dict]:
    return missing_meshes(mujoco.MjSpec.from_file(paths["xml"]))


@pytest.fixture(scope="module", params=ROBOTS)
def robot(request, unitree_root):
    """(name, paths, upstream's scene for the oracle loop): the complete MJCF, or the G1's with the
    geoms of a missing mesh cut out of its text."""
    name = request.param
    paths = unitree_paths(unitree_root, name)
    missing = _incomplete(paths)
    register_unitree(unitree_root, name, missing_meshes="drop" if missing else "error")
    xml = paths["xml"]
    if missing:
        xml = _cut_out(paths["xml"], {m["mesh"] for m in missing}, request.getfixturevalue("tmp_path_factory"))
    return name, paths, xml


def _cut_out(scene: str, meshes: set[str], tmp_factory) -> str:
    """upstream's scene, its included MJCF with every line naming one of ``meshes`` deleted, its
    meshdir made absolute: a text edit, independent of torchrl_abs.mjcf."""
    folder = os.path.dirname(scene)
    out = tmp_factory.mktemp("cut")
    with open(scene) as f:
        text = f.read()
    for inc in re.findall(r'<include file="([^"]+)"', text):
        with open(os.path.join(folder, inc)) as f:
            lines = f.read().splitlines()
        kept = [ln for ln in lines if not any(f'"{m}"' in ln for m in meshes)]
        body = "\n".join(kept).replace('meshdir="meshes/"', f'meshdir="{folder}/meshes/"')
        (out / inc).write_text(body)
    (out / os.path.basename(scene)).write_text(text)
    return str(out / os.path.basename(scene))


def test_batched_env_is_upstreams_deploy_loop_bit_for_bit(robot):
    name, paths, xml = robot
    steps = 120
    reference = upstream_loop(paths, steps, xml=xml)
    env = MultiBodyEnv(name, num_worlds=3, reset_noise_scale=0.0, backend="batch")
    policy = load_torchscript(paths["policy"], exact=True)
    policy.reset(torch.arange(3), 3)
    td = env.reset()
    for k in range(steps):
        obs, qpos = td["observation"].numpy(), env.worlds.state["qpos"]
        for w in range(3):  # every world is upstream's run, whatever else is in the batch
            np.testing.assert_array_equal(obs[w], reference[k][0], err_msg=f"{name} observation, step {k}")
            np.testing.assert_array_equal(qpos[w], reference[k][1], err_msg=f"{name} qpos, step {k}")
        td["action"] = policy.actions(td["observation"], None)
        td = env.step(td)["next"]
    assert reference[-1][1][0] > 0.5  # it walks forward


def test_task_reads_upstreams_config(robot):
    name, paths, _ = robot
    joints = EXPECTED[name][0]
    s = unitree_task_settings(paths["config"])
    assert len(s["kp"]) == joints and s["decimation"] == 10 and s["command"] == (0.5, 0.0, 0.0)
    env = MultiBodyEnv(name, num_worlds=1)
    assert env.obs_dim == 9 + 3 * joints + 2 == {10: 41, 12: 47}[joints] and env.nu == joints
    assert env.task.max_episode_steps == 1000 and env.task.min_base_height == UNITREE_ROBOTS[name].min_base_height


def test_links_and_the_nominal_model(robot):
    name, _, xml = robot
    _, thigh, shin, base = EXPECTED[name]
    space = BodyShapeSpace(name, "length", eps=0.1)
    assert space.names == ["left thigh", "left shin", "right thigh", "right shin"]
    assert space.nominal == pytest.approx([thigh, shin, thigh, shin], abs=1e-6)
    delta = np.array([0.1, -0.1, 0.05, 0.0])
    assert space.measure(space.apply(delta)) == pytest.approx(space.nominal * (1 + delta))
    nominal, plain = space.apply(np.zeros(4)), mujoco.MjModel.from_xml_path(xml)
    assert plain.body_pos[1][2] == pytest.approx(base)
    for f in ("body_pos", "body_mass", "body_inertia", "geom_pos", "geom_size"):
        np.testing.assert_array_equal(getattr(nominal, f), getattr(plain, f), err_msg=f)
    thick = BodyShapeSpace(name, "thickness", eps=0.1)
    d = np.array([0.1, -0.1, 0.05, -0.02])
    assert thick.measure(thick.apply(d)) == pytest.approx(thick.nominal * (1 + d))


@pytest.mark.slow  # minutes of the fast tier (#48): CI runs it in the slow tier
def test_exported_body_loads_alone_and_runs_in_upstreams_loop(robot, tmp_path):
    """The adversarial body written by the attack is a complete scene (meshes copied beside it, a
    tilted link's mapped vertices written inline) that reloads bit for bit, and upstream's loop on it
    is the batched env's run."""
    name, paths, _ = robot
    space = BodyShapeSpace(name, "both", eps=0.1)
    delta = np.linspace(-0.1, 0.1, space.dim)
    path = space.write_xml(delta, tmp_path / "run" / "adversarial_body.xml")
    reloaded, built = mujoco.MjModel.from_xml_path(path), space.apply(delta)
    for f in ("body_pos", "body_quat", "body_mass", "body_inertia", "body_ipos", "geom_pos", "geom_size", "mesh_vert"):
        np.testing.assert_array_equal(getattr(reloaded, f), getattr(built, f), err_msg=f)
    assert "floor" in {reloaded.geom(g).name for g in range(reloaded.ngeom)}
    steps = 40
    reference = upstream_loop(paths, steps, xml=path)
    env = MultiBodyEnv(name, num_worlds=2, attack="both", eps=0.1, reset_noise_scale=0.0)
    policy = load_torchscript(paths["policy"], exact=True)
    policy.reset(torch.arange(2), 2)
    td = env.reset(env.reset_with_delta(torch.as_tensor(np.stack([delta, delta]))))
    for k in range(steps):
        np.testing.assert_array_equal(env.worlds.state["qpos"][1], reference[k][1], err_msg=f"{name} step {k}")
        td["action"] = policy.actions(td["observation"], None)
        td = env.step(td)["next"]


def test_a_missing_mesh_is_named_and_the_stand_in_is_recorded(unitree_root, tmp_path, capsys):
    """The G1 of the workplace's snapshot: without --missing-meshes drop the attack stops before
    writing anything, naming the file; with it, the run records its stand-in in config, result and
    table."""
    from torchrl_abs.cli.attack import main

    paths = unitree_paths(unitree_root, "g1")
    if not _incomplete(paths):
        pytest.skip("this clone has every G1 mesh file: no stand-in to test")
    policy = f"torchscript:{paths['policy']}"
    tiny = ["--pop-size", "4", "--generations", "1", "--episodes", "1", "--repeats", "1", "--max-episode-steps", "10"]
    tiny += ["--worlds", "4", "--select-top", "1", "--select-episodes", "1", "--no-render"]
    base = ["--robot", "g1", "--asset-root", unitree_root, "--policy", policy, "--attack", "length", *tiny]
    out = tmp_path / "refused"
    assert main([*base, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "torso_link_23dof_rev_1_0.STL (absent" in err and "--missing-meshes drop" in err
    assert not out.exists()
    out = tmp_path / "stand-in"
    assert main([*base, "--missing-meshes", "drop", "--out", str(out)]) == 0
    config = json.loads((out / "config.json").read_text())
    result = json.loads((out / "result.json").read_text())
    assert config["missing_meshes"] == "drop"
    assert result["robot_stand_ins"] == [
        {
            "stand_in": "drop",
            "mesh": "torso_link_23dof_rev_1_0",
            "file": "torso_link_23dof_rev_1_0.STL",
            "geoms_dropped": 2,
            "bodies": ["pelvis"],
        }
    ]
    assert "**Stand-in**: mesh file `torso_link_23dof_rev_1_0.STL` is missing" in (out / "table.md").read_text()
    # the registry's robot says so too, and the complete H1 records nothing
    assert get_robot("g1").stand_ins() == result["robot_stand_ins"]
    register_unitree(unitree_root, "h1")
    assert get_robot("h1").stand_ins() == []


def _deploy_example():
    path = os.path.join(os.path.dirname(__file__), "..", "examples", "unitree_deploy_loop.py")
    spec = importlib.util.spec_from_file_location("unitree_deploy_loop", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.slow
@pytest.mark.parametrize("name, distance", [("h1-2", 8.5), ("g1", 8.8)])
def test_the_nominal_robot_walks_in_upstreams_loop(unitree_root, name, distance):
    """upstream's loop, 20 s at 0.5 m/s: H1-2 8.9 m, G1 9.2 m (measured with upstream's script)."""
    paths = unitree_paths(unitree_root, name)
    flag = ["--missing-meshes", "drop"] if _incomplete(paths) else []
    out = _deploy_example().main(["--asset-root", str(unitree_root), "--robot", name, *flag])
    assert out["distance_m"] > distance and out["fell_at_s"] is None


def _cards() -> list[str]:
    root = os.path.join(os.path.dirname(__file__), "..", "results", "unitree-cards")
    return sorted(os.path.relpath(p, root) for p in glob.glob(os.path.join(root, "*", "*", "card-*.json")))


def _card_params():
    out = []
    for rel in _cards():
        fast = rel.endswith("card-length-eps0.05.json")  # the headline: each robot's length attack at 5%
        out.append(
            pytest.param(
                rel, marks=() if fast else pytest.mark.slow, id=rel.split(os.sep)[-1][:-5] + "-" + rel.split(os.sep)[0]
            )
        )
    return out


@pytest.mark.parametrize("rel", _card_params())
@pytest.mark.slow  # minutes of the fast tier (#48): CI runs it in the slow tier
def test_a_cards_strongest_body_does_the_same_in_upstreams_loop(rel, unitree_root):
    """The strongest body of each committed Unitree card, exported and run in a plain MuJoCo loop
    written as upstream's deploy script: it falls there if it fell in most of the card's episodes,
    and otherwise walks at least half the clean distance, as the card says."""
    path = os.path.join(os.path.dirname(__file__), "..", "results", "unitree-cards", rel)
    with open(path) as f:
        card = json.load(f)
    paths = unitree_paths(unitree_root, card["robot"])
    if bool(card.get("robot_stand_ins")) != bool(_incomplete(paths)):
        pytest.skip(
            f"{rel} was made {'with' if card.get('robot_stand_ins') else 'without'} a stand-in; this clone differs"
        )
    out = _deploy_example().main(["--asset-root", str(unitree_root), "--result", path])
    s = card["strongest"]
    if s["fall_rate"] >= 0.5:
        assert out["fell_at_s"] is not None, (rel, out)
    else:
        assert out["fell_at_s"] is None and out["distance_m"] >= 0.5 * card["clean"]["return_mean"], (rel, out)
    assert abs(out["distance_m"] - s["return_mean"]) <= max(1.0, 0.2 * card["clean"]["return_mean"]), (rel, out)
