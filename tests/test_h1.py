"""The Unitree H1 and its pretrained policy (unitreerobotics/unitree_rl_gym), run by the batched env
exactly as upstream's deploy script runs them in plain MuJoCo. Skipped without the assets."""

from __future__ import annotations

import os

import mujoco
import numpy as np
import pytest
import torch
from upstream_deploy import upstream_loop

from torchrl_abs.envs import MultiBodyEnv
from torchrl_abs.morphology import BodyShapeSpace
from torchrl_abs.morphology.links import scale_inertial
from torchrl_abs.policies.adapters import load_torchscript
from torchrl_abs.robots.unitree import h1_paths, h1_task_settings, register_h1


@pytest.fixture(scope="module")
def h1(unitree_root):
    register_h1(unitree_root)
    return h1_paths(unitree_root)


def test_episodes_with_reset_noise_are_upstreams_from_the_same_start(h1):
    """The Evaluator's episodes (seeded reset noise, the policy's memory reset per episode) walk
    the distance upstream's loop walks from the same initial state."""
    from torchrl_abs.evaluation import Evaluator

    steps = 60
    ev = Evaluator(
        "h1",
        load_torchscript(h1["policy"], exact=True),
        attack="length",
        eps=0.05,
        num_worlds=2,
        max_episode_steps=steps,
        deterministic=True,
    )
    seeds = torch.tensor([[7, 8, 9]])
    out = ev.evaluate(torch.zeros(1, 4), 3, seeds=seeds)
    task, model = ev.env.task, ev.env._nominal_model
    for m, seed in enumerate(seeds[0].tolist()):
        qpos, qvel = task.reset_state(np.random.default_rng(seed), model.qpos0[None], model)
        ref = upstream_loop(h1, steps + 1, qpos[0], qvel[0])
        distance = ref[steps][1][0] - ref[0][1][0]
        # the return sums each step's displacement: the distance up to float rounding
        assert float(out["return"][0, m]) == pytest.approx(distance, rel=1e-7)
        assert not bool(out["fell"][0, m])


def test_h1_task_reads_upstreams_config(h1):
    s = h1_task_settings(h1["config"])
    assert s["decimation"] == 10 and s["physics_dt"] == 0.002 and s["command"] == (0.5, 0.0, 0.0)
    env = MultiBodyEnv("h1", num_worlds=1)
    assert env.obs_dim == 41 and env.nu == 10 and env.task.max_episode_steps == 1000  # 20 s at 50 Hz


def test_h1_links_and_mass_rule(h1):
    space = BodyShapeSpace("h1", "length", eps=0.1)
    assert space.names == ["left thigh", "left shin", "right thigh", "right shin"]
    assert space.nominal == pytest.approx([0.4, 0.4, 0.4, 0.4])
    built = space.build(np.array([0.1, -0.1, 0.05, 0.0]))
    m = built.model
    assert space.measure(m) == pytest.approx([0.44, 0.36, 0.42, 0.4])
    ref = space.body.model
    b = m.body("left_hip_pitch_link").id
    assert m.body_mass[b] == pytest.approx(ref.body_mass[b] * 1.1)
    assert m.body_mass[m.body("left_ankle_link").id] == ref.body_mass[m.body("left_ankle_link").id]
    assert built.root_shift == pytest.approx(0.02, abs=1e-6)  # the right leg grew by 2 cm
    # zero delta: the MJCF as upstream compiles it
    nominal = space.apply(np.zeros(4))
    plain = mujoco.MjModel.from_xml_path(h1["xml"])
    for f in ("body_pos", "body_mass", "body_inertia", "geom_pos", "mesh_vert"):
        np.testing.assert_array_equal(getattr(nominal, f), getattr(plain, f), err_msg=f)


@pytest.mark.parametrize("mode", ["exact", "convex"])
def test_mass_rule_on_the_h1_thigh_mesh(h1, mode):
    """MuJoCo's inertia of the H1 thigh mesh, compiled from its geometry, scaled by the link's
    length and thickness factors, against the rule applied to the unscaled mesh's inertia (MuJoCo's
    exact volume integral and its convex hull's; the ``legacy`` approximation is 0.02% off)."""
    import os

    mesh = os.path.join(os.path.dirname(h1["xml"]), "meshes", "left_hip_pitch_link.STL")

    def compile_(scale):
        factors = " ".join(map(str, scale))
        xml = f"""<mujoco><asset><mesh name="m" file="{mesh}" inertia="{mode}" scale="{factors}"/></asset>
        <worldbody><body><joint axis="0 1 0"/><geom type="mesh" mesh="m"/></body></worldbody></mujoco>"""
        return mujoco.MjModel.from_xml_string(xml)

    S = np.array([0.93, 0.93, 1.08])  # thinner, longer along z (the thigh's axis)
    a, b = compile_(np.ones(3)), compile_(S)
    mass, ipos, iquat, inertia = scale_inertial(
        a.body_mass[1], a.body_ipos[1], a.body_iquat[1], a.body_inertia[1], np.zeros(3), S
    )
    assert mass == pytest.approx(b.body_mass[1], rel=1e-9)
    np.testing.assert_allclose(ipos, b.body_ipos[1], atol=1e-9)
    full = np.zeros(9)
    mujoco.mju_quat2Mat(full, iquat)
    R = full.reshape(3, 3)
    Rb = np.zeros(9)
    mujoco.mju_quat2Mat(Rb, b.body_iquat[1])
    Rb = Rb.reshape(3, 3)
    np.testing.assert_allclose(
        R @ np.diag(inertia) @ R.T, Rb @ np.diag(b.body_inertia[1]) @ Rb.T, atol=1e-6 * b.body_inertia[1].max()
    )  # MuJoCo's eigen solver's precision


@pytest.mark.slow  # the recipe end to end on the H1 (about 10 s)
def test_a_tiny_attack_on_h1_end_to_end(h1, unitree_root, tmp_path, capsys):
    """The recipe's attack on the H1 with its TorchScript policy, by asset folder: a result with the
    links' table, the adversarial MJCF and the pictures."""
    import json

    from torchrl_abs.cli.attack import main

    out = tmp_path / "h1-attack"
    rc = main([
        "--robot", "h1", "--asset-root", unitree_root, "--policy", f"torchscript:{h1['policy']}",
        "--attack", "length", "--eps", "0.05", "--pop-size", "4", "--generations", "1", "--episodes", "1",
        "--repeats", "1", "--max-episode-steps", "15", "--worlds", "4", "--select-top", "1", "--select-episodes", "1",
        "--render-steps", "6", "--out", str(out),
    ])  # fmt: skip
    assert rc == 0
    result = json.loads((out / "result.json").read_text())
    # metres walked print to 4 significant digits, not rounded to whole metres
    assert f"clean {result['clean_reward']['mean']:.4g} -> attacked" in capsys.readouterr().out
    assert result["parts"] == ["left thigh", "left shin", "right thigh", "right shin"]
    assert max(abs(d) for d in result["delta_best"]) <= 0.05
    config = json.loads((out / "config.json").read_text())
    # the asset root is recorded relative to the working directory the run was made in (portable)
    assert os.path.abspath(config["asset_root"]) == os.path.abspath(unitree_root)
    assert config["policy"].startswith("torchscript:")
    for name in ("adversarial_body.xml", "body.png", "table.md"):
        assert (out / name).is_file(), name


def test_h1_needs_its_asset_folder(monkeypatch):
    from torchrl_abs.attack import AttackConfig, preflight
    from torchrl_abs.robots import provide_robot

    monkeypatch.delenv("UNITREE_RL_GYM", raising=False)
    with pytest.raises(ValueError, match=r"git clone https://github\.com/unitreerobotics/unitree_rl_gym"):
        provide_robot("h1")
    with pytest.raises(ValueError, match=r"asset_root .* has no resources/robots/h1/scene.xml"):
        preflight(AttackConfig(robot="h1", asset_root="."), policy=False)
    with pytest.raises(
        ValueError, match=r"asset_root is for the robots read from their files \(g1, h1, h1-2, .*not 'walker2d'"
    ):
        provide_robot("walker2d", "/somewhere")


def test_the_batched_recurrent_policy_is_upstreams_up_to_rounding(h1):
    """The default (batched) way to run the recurrent policy: every world keeps its own memory (worlds
    reset at different times stay apart), and it tracks the exact world-by-world calls to float
    rounding over a second of walking."""
    env = MultiBodyEnv("h1", num_worlds=3, reset_noise_scale=0.0)
    fast, exact = load_torchscript(h1["policy"]), load_torchscript(h1["policy"], exact=True)
    assert not fast.batch_invariant and fast.describe()["exact"] is False
    for p in (fast, exact):
        p.reset(torch.arange(3), 3)
    td = env.reset()
    obs = td["observation"]
    a_fast, a_exact = fast.actions(obs, None), exact.actions(obs, None)
    torch.testing.assert_close(a_fast, a_exact, rtol=0, atol=1e-5)
    fast.reset(torch.tensor([1]), 3)  # world 1 forgets; the others keep their memory
    again = fast.actions(obs, None)
    assert torch.equal(again[1], a_fast[0]) or torch.allclose(again[1], a_fast[0], atol=1e-6)
    assert not torch.allclose(again[0], a_fast[0], atol=1e-6)


def _deploy_example():
    import importlib.util
    import os

    path = os.path.join(os.path.dirname(__file__), "..", "examples", "unitree_deploy_loop.py")
    spec = importlib.util.spec_from_file_location("unitree_deploy_loop", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_published_h1_body_fells_upstreams_own_loop(h1, unitree_root, capsys):
    """The body the default search reports for the H1 (length, eps 0.05), exported and run in a plain
    MuJoCo loop written as upstream's deploy script: it falls within two seconds, under half a metre."""
    import os

    result = os.path.join(os.path.dirname(__file__), "..", "results", "h1", "length-eps0.05-corners", "result.json")
    out = _deploy_example().main(["--asset-root", str(unitree_root), "--result", result])
    assert out["distance_m"] <= 0.5 and out["fell_at_s"] is not None and out["fell_at_s"] < 2.0
    assert "walked" in capsys.readouterr().out


@pytest.mark.slow
def test_the_nominal_h1_walks_in_upstreams_loop(h1, unitree_root):
    out = _deploy_example().main(["--asset-root", str(unitree_root)])
    assert out["distance_m"] > 8.5 and out["fell_at_s"] is None
