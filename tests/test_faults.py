"""Bad inputs and faults: each gives one clear error (or a counted, reported outcome); the files stay as they were."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from tensordict import TensorDict

from torchrl_abs.envs import MultiBodyEnv
from torchrl_abs.policies import PolicySpec, load_policy, load_policy_file, make_actor, save_policy


@pytest.mark.parametrize("robot", ["walker2d", "ant"])
def test_action_of_the_wrong_shape_is_refused_on_every_backend(robot):
    env = MultiBodyEnv(robot, num_worlds=3, max_episode_steps=10)
    td = env.reset()
    td["action"] = torch.zeros(3, 1)
    with pytest.raises(ValueError, match=rf"action must have shape \(3, {env.nu}\)"):
        env.step(td)
    env.close()


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf")])
def test_non_finite_action_ends_the_episode_as_unstable(bad):
    env = MultiBodyEnv("walker2d", num_worlds=3, max_episode_steps=10)
    td = env.reset()
    action = torch.zeros(3, env.nu)
    action[1, 2] = bad
    td["action"] = action
    nxt = env.step(td)["next"]
    assert torch.isfinite(nxt["reward"]).all() and torch.isfinite(nxt["observation"]).all()
    assert nxt["info", "unstable"].tolist() == [False, True, False]
    assert nxt["terminated"].reshape(-1).tolist() == [False, True, False]
    env.close()


def test_evaluator_counts_non_finite_policies_as_unstable_falls():
    from torchrl_abs.evaluation import Evaluator

    torch.manual_seed(0)
    policy = make_actor(PolicySpec(17, 6, (-1.0,) * 6, (1.0,) * 6))
    with torch.no_grad():
        for p in policy.parameters():
            p.fill_(float("nan"))
    ev = Evaluator("walker2d", policy, num_worlds=4, max_episode_steps=20)
    out = ev.evaluate(torch.zeros(2, 7, dtype=torch.float64), 2)
    assert out["unstable"].all() and out["fell"].all() and torch.isfinite(out["return"]).all()
    ev.close()


def test_morphology_transform_on_the_wrong_robot_changes_nothing():
    from torchrl.envs import GymEnv, TransformedEnv

    from torchrl_abs.envs import MorphologyTransform

    base = GymEnv("Walker2d-v5")
    model = base._env.unwrapped.model
    before = {k: getattr(model, k).copy() for k in ("body_mass", "actuator_gear", "geom_size", "body_pos")}
    env = TransformedEnv(base, MorphologyTransform("dmc-walker", attack="length", eps=0.05))
    with pytest.raises(ValueError, match="wrong robot"):
        env.reset(TensorDict({("morph", "delta"): torch.full((7,), 0.05, dtype=torch.float64)}))
    for k, v in before.items():
        np.testing.assert_array_equal(getattr(model, k), v, err_msg=k)
    env.close()


def _tampered(tmp_path, policy_file, change) -> str:
    payload = load_policy_file(policy_file)
    change(payload)
    path = tmp_path / "tampered.pt"
    torch.save(payload, path)
    return str(path)


def _relabel(payload):
    payload["robot"] = "ant"


def _drop_key(payload):
    del payload["spec"]["act_dim"]


def _huge_hidden(payload):
    payload["spec"]["hidden"] = [10**9, 10**9]


def _nan_weights(payload):
    key = next(k for k in payload["actor_state"] if k.endswith("weight"))
    payload["actor_state"][key] = torch.full_like(payload["actor_state"][key], float("nan"))


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (_relabel, "labelled robot 'ant', whose observation has 105 and action 8 entries"),
        (_drop_key, "spec lacks ['act_dim']"),
        (_huge_hidden, "implausible sizes"),
        (_nan_weights, "non-finite"),
    ],
)
def test_tampered_policy_files_are_refused_before_anything_is_built(tmp_path, policy_file, change, message):
    path = _tampered(tmp_path, policy_file, change)
    with pytest.raises(ValueError, match=pytest.importorskip("re").escape(message)):
        load_policy(path)


def test_tampered_policy_is_refused_by_the_recipes_without_writing(tmp_path, policy_file, capsys):
    from torchrl_abs.cli import attack, evaluate

    path = _tampered(tmp_path, policy_file, _nan_weights)
    out = tmp_path / "run"
    assert attack.main(["--policy", path, "--out", str(out), "--no-render"]) == 2
    assert "non-finite" in capsys.readouterr().err and not out.exists()
    assert evaluate.main(["--policy", path, "--episodes", "2"]) == 2
    assert "non-finite" in capsys.readouterr().err


def test_policy_with_the_wrong_robot_sizes_is_refused(tmp_path):
    spec = PolicySpec(20, 6, (-1.0,) * 6, (1.0,) * 6)
    path = save_policy(tmp_path / "p.pt", make_actor(spec), spec, robot="walker2d")
    with pytest.raises(ValueError, match="takes 20 and gives 6"):
        load_policy(path)
