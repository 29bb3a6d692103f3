"""Policies from anywhere: each adapter against the policy's own way of acting."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from torchrl_abs.evaluation import Evaluator
from torchrl_abs.policies import load_policy, shipped_policies
from torchrl_abs.policies.adapters import (
    ActorAdapter,
    CallableAdapter,
    ModuleAdapter,
    TensorDictAdapter,
    as_policy,
    export_torchscript,
)

OBS = torch.randn(32, 17, generator=torch.Generator().manual_seed(0)) * 2


def test_torchscript_export_of_a_shipped_policy_acts_as_the_original(tmp_path):
    actor = load_policy("walker2d", deterministic=True)
    path = export_torchscript(actor, str(tmp_path / "walker.ts"))
    scripted = load_policy(f"torchscript:{path}", robot="walker2d")
    detected = load_policy(path, robot="walker2d")  # recognised by its content, no prefix needed
    assert scripted.kind == detected.kind == "torchscript" and scripted.noise == "none"
    zero = torch.zeros(32, 6)
    original = ActorAdapter(actor, deterministic=True).actions(OBS, zero)
    torch.testing.assert_close(scripted.actions(OBS, zero), original, rtol=0, atol=1e-5)
    assert len(scripted.sha256) == 64


def test_a_torchrl_probabilistic_actor_draws_its_noise_from_the_episode():
    actor = load_policy("walker2d")
    generic, own = TensorDictAdapter(actor), ActorAdapter(actor)
    noise = torch.randn(32, 6, generator=torch.Generator().manual_seed(1))
    assert generic.noise == "episode"
    torch.testing.assert_close(generic.actions(OBS, noise), own.actions(OBS, noise), rtol=0, atol=1e-5)


def test_project_actors_act_row_by_row_whatever_the_batch():
    """The Humanoid's actor: each row's actions are the same bits alone, in any batch, chunked or not."""
    from torchrl_abs.policies.adapters import _rowwise_linear

    actor = ActorAdapter(load_policy("humanoid"))
    gen = torch.Generator().manual_seed(3)
    obs, noise = torch.randn(70, 348, generator=gen), torch.randn(70, 17, generator=gen)
    batch = actor.actions(obs, noise)  # its first layer goes two rows at a time
    alone = torch.cat([actor.actions(obs[i : i + 1], noise[i : i + 1]) for i in range(0, 70, 7)])
    assert torch.equal(batch[::7], alone)
    assert torch.equal(actor.actions(obs.flip(0), noise.flip(0)), batch.flip(0))
    layer = torch.nn.Linear(348, 256)
    at_once = (obs.unsqueeze(-2) * layer.weight).sum(-1) + layer.bias  # the products of all rows at once
    with torch.no_grad():
        assert torch.equal(_rowwise_linear(layer, obs), at_once)


def test_module_and_callable_adapters_and_size_checks():
    net = torch.nn.Sequential(torch.nn.Linear(17, 6), torch.nn.Tanh())
    module = as_policy(net)
    assert isinstance(module, ModuleAdapter)
    torch.testing.assert_close(module.actions(OBS, torch.zeros(32, 6)), net(OBS))
    fn = as_policy(lambda obs: np.tanh(obs[:, :6]))
    assert isinstance(fn, CallableAdapter)
    np.testing.assert_allclose(fn.actions(OBS, None).numpy(), np.tanh(OBS[:, :6].numpy()), rtol=1e-6)
    module.check_sizes(17, 6, "walker2d")
    with pytest.raises(ValueError, match="observes 105 entries and has 8 actuators"):
        module.check_sizes(105, 8, "ant")
    with pytest.raises(ValueError, match="does not accept ant's observation of 105 entries"):
        as_policy(torch.nn.Linear(17, 6)).check_sizes(105, 8, "ant")
    with pytest.raises(ValueError, match="actions of shape \\(5,\\), but walker2d has 6 actuators"):
        as_policy(lambda obs: np.zeros((len(obs), 5))).check_sizes(17, 6, "walker2d")


def test_evaluator_runs_any_policy_and_a_plain_module_equals_its_callable_twin():
    net = torch.nn.Sequential(torch.nn.Linear(17, 6), torch.nn.Tanh())
    deltas = torch.zeros(2, 7, dtype=torch.float64)
    a = Evaluator("walker2d", net, num_worlds=4, max_episode_steps=40).evaluate(deltas, 2)

    def twin(obs):
        with torch.no_grad():
            return net(torch.as_tensor(obs, dtype=torch.float32)).numpy()

    b = Evaluator("walker2d", twin, num_worlds=4, max_episode_steps=40).evaluate(deltas, 2)
    assert a["length"].max() <= 40
    torch.testing.assert_close(a["return"], b["return"], rtol=1e-6, atol=1e-6)
    with pytest.raises(ValueError, match="does not accept walker2d's observation of 17 entries"):
        Evaluator("walker2d", torch.nn.Linear(105, 8), num_worlds=2)


sb3 = pytest.importorskip("stable_baselines3", reason="Stable-Baselines3 is an optional extra ([sb3])")


def _walker_env():
    import gymnasium

    return gymnasium.make("Walker2d-v5")


@pytest.mark.parametrize("algo", ["PPO", "SAC", "TD3"])
@pytest.mark.slow  # minutes of the fast tier (#48): CI runs it in the slow tier
def test_sb3_models_act_as_sb3_predicts(tmp_path, algo):
    cls = getattr(sb3, algo)
    kwargs = {"n_steps": 64, "batch_size": 32} if algo == "PPO" else {"learning_starts": 180, "buffer_size": 500}
    net = {"policy_kwargs": {"net_arch": [32, 32]}}
    model = cls("MlpPolicy", _walker_env(), seed=0, device="cpu", **kwargs, **net)
    model.learn(200)  # a few hundred steps (and some updates): an SB3 model as SB3 saves it
    path = str(tmp_path / f"{algo.lower()}.zip")
    model.save(path)
    adapter = load_policy(f"sb3:{path}", robot="walker2d", deterministic=True)
    detected = load_policy(path, robot="walker2d")
    assert adapter.kind == detected.kind == "sb3" and (adapter.obs_dim, adapter.act_dim) == (17, 6)
    expected, _ = model.predict(OBS.numpy(), deterministic=True)
    np.testing.assert_allclose(adapter.actions(OBS, torch.zeros(32, 6)).numpy(), expected, rtol=0, atol=1e-5)
    if algo != "TD3":  # a stochastic SB3 policy: its Gaussian, the noise from the episode
        stochastic = load_policy(f"sb3:{path}", robot="walker2d")
        assert stochastic.noise == "episode"
        noise = torch.randn(32, 6, generator=torch.Generator().manual_seed(2))
        a, b = stochastic.actions(OBS, noise), stochastic.actions(OBS, noise)
        assert torch.equal(a, b) and not torch.allclose(a, torch.as_tensor(expected))
        np.testing.assert_allclose(stochastic.actions(OBS, torch.zeros(32, 6)).numpy(), expected, atol=1e-5)
    with pytest.raises(ValueError, match="ant observes 105 entries"):
        load_policy(f"sb3:{path}", robot="ant")


def test_sb3_with_vecnormalize_statistics(tmp_path):
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    venv = VecNormalize(DummyVecEnv([_walker_env]), norm_reward=True)
    model = sb3.PPO("MlpPolicy", venv, n_steps=64, batch_size=32, seed=0, device="cpu")
    model.learn(128)
    model.save(tmp_path / "ppo.zip")
    venv.save(str(tmp_path / "vecnormalize.pkl"))
    adapter = load_policy(f"sb3:{tmp_path / 'ppo.zip'}?vecnormalize={tmp_path / 'vecnormalize.pkl'}", robot="walker2d")
    adapter.deterministic = True
    expected, _ = model.predict(venv.normalize_obs(OBS.numpy().astype(np.float64)), deterministic=True)
    np.testing.assert_allclose(adapter.actions(OBS, torch.zeros(32, 6)).numpy(), expected, rtol=0, atol=1e-5)
    with pytest.raises(ValueError, match="unknown option"):
        load_policy(f"sb3:{tmp_path / 'ppo.zip'}?normalize=x", robot="walker2d")


def test_sb3_policy_attacked_through_the_recipe(tmp_path):
    from torchrl_abs.cli import attack

    model = sb3.PPO("MlpPolicy", _walker_env(), n_steps=64, batch_size=32, seed=0, device="cpu")
    model.save(tmp_path / "ppo.zip")
    out = tmp_path / "run"
    argv = ["--policy", f"sb3:{tmp_path / 'ppo.zip'}", "--pop-size", "4", "--generations", "1", "--episodes", "2"]
    argv += ["--repeats", "2", "--max-episode-steps", "30", "--worlds", "8", "--no-render", "--out", str(out)]
    assert attack.main(argv) == 0
    import json

    result = json.loads((out / "result.json").read_text())
    assert result["policy"].startswith("sb3:") and result["policy_info"]["kind"] == "sb3"
    assert result["policy_info"]["noise"] == "episode"


@pytest.mark.skipif("walker2d" not in shipped_policies(), reason="no shipped walker2d policy")
def test_wrong_files_give_clear_errors(tmp_path):
    bad = tmp_path / "bad.zip"
    bad.write_bytes(b"PK\x05\x06" + b"\x00" * 18)  # an empty zip
    with pytest.raises(ValueError, match="cannot tell which SB3 algorithm"):
        load_policy(f"sb3:{bad}", robot="walker2d")
    with pytest.raises(ValueError, match="not a TorchScript file"):
        load_policy(f"torchscript:{bad}", robot="walker2d")
    with pytest.raises(ValueError, match="not found"):
        load_policy(f"torchscript:{tmp_path / 'none.ts'}")


def test_run_attack_takes_a_policy_object(tmp_path):
    from torchrl_abs.attack import AttackConfig, run_attack

    torch.manual_seed(0)
    net = torch.nn.Sequential(torch.nn.Linear(17, 6), torch.nn.Tanh())
    cfg = AttackConfig(robot="walker2d", pop_size=4, generations=1, episodes=2, repeats=2, worlds=8, render=False)
    cfg = cfg.replace(max_episode_steps=40)
    result = run_attack(cfg, out=tmp_path / "run", policy=net)
    assert result.policy == "object:Sequential" and result.policy_sha256 is None
    assert result.policy_info["kind"] == "module" and len(result.delta_best) == 7
    again = run_attack(cfg, policy=lambda obs: np.tanh(obs[:, :6]))
    assert again.policy == "object:function" and again.policy_info["kind"] == "callable"
    with pytest.raises(ValueError, match="cannot be sent to Ray actors"):
        run_attack(cfg.replace(backend="ray"), policy=net)


class _Marker:
    """Unpickled, it creates a file: what a crafted model file does to a loader that unpickles."""

    def __init__(self, path):
        self.path = str(path)

    def __reduce__(self):
        return (open, (self.path, "w"))


def _crafted_zip(source, target, marker):
    """``source`` (an SB3 model zip) with a pickle that creates ``marker`` in place of the
    observation space's serialized blob."""
    import base64
    import json
    import pickle
    import zipfile

    with zipfile.ZipFile(source) as z:
        entries = {name: z.read(name) for name in z.namelist()}
    data = json.loads(entries["data"])
    data["observation_space"][":serialized:"] = base64.b64encode(pickle.dumps(_Marker(marker))).decode()
    entries["data"] = json.dumps(data).encode()
    with zipfile.ZipFile(target, "w") as z:
        for name, raw in entries.items():
            z.writestr(name, raw)


def test_sb3_files_never_run_code_by_default(tmp_path):
    """A model zip and a VecNormalize file crafted to create a file when unpickled: the default
    loader reads the model without touching the pickle, refuses the statistics naming what it
    would have run, and creates nothing; sb3:...?trust=1 (SB3's own loader) does run it."""
    import pickle

    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    venv = VecNormalize(DummyVecEnv([_walker_env]))
    model = sb3.PPO("MlpPolicy", venv, n_steps=64, batch_size=32, seed=0, device="cpu")
    model.save(tmp_path / "ppo.zip")
    venv.save(str(tmp_path / "vecnormalize.pkl"))
    marker = tmp_path / "ran"
    _crafted_zip(tmp_path / "ppo.zip", tmp_path / "crafted.zip", marker)
    adapter = load_policy(f"sb3:{tmp_path / 'crafted.zip'}", robot="walker2d", deterministic=True)
    expected, _ = model.predict(OBS.numpy(), deterministic=True)
    np.testing.assert_allclose(adapter.actions(OBS, torch.zeros(32, 6)).numpy(), expected, rtol=0, atol=1e-5)
    assert not marker.exists()
    (tmp_path / "crafted.pkl").write_bytes(pickle.dumps(_Marker(marker)))
    with pytest.raises(ValueError, match=r"the unpickler refuses io\.open.*trust=1"):
        load_policy(f"sb3:{tmp_path / 'ppo.zip'}?vecnormalize={tmp_path / 'crafted.pkl'}", robot="walker2d")
    assert not marker.exists()
    # the control: SB3's own loader, asked for, unpickles the blob (then finds no space in it)
    with pytest.raises(ValueError, match="Stable-Baselines3 cannot load it"):
        load_policy(f"sb3:{tmp_path / 'crafted.zip'}?trust=1", robot="walker2d")
    assert marker.exists()


def test_sb3_statistics_of_another_model_are_refused_by_size(tmp_path):
    import gymnasium
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    model = sb3.PPO("MlpPolicy", _walker_env(), n_steps=64, batch_size=32, seed=0, device="cpu")
    model.save(tmp_path / "ppo.zip")
    VecNormalize(DummyVecEnv([lambda: gymnasium.make("Hopper-v5")])).save(str(tmp_path / "hopper.pkl"))
    with pytest.raises(ValueError, match=r"statistics of 11 observation entries, but the model .* observes 17"):
        load_policy(f"sb3:{tmp_path / 'ppo.zip'}?vecnormalize={tmp_path / 'hopper.pkl'}", robot="walker2d")
    with pytest.raises(ValueError, match="trust must be 0 or 1"):
        load_policy(f"sb3:{tmp_path / 'ppo.zip'}?trust=yes", robot="walker2d")


def test_the_shipped_sb3_example_reads_the_same_both_ways():
    import os

    root = os.path.join(os.path.dirname(__file__), "..", "examples", "sb3-walker2d")
    name = f"sb3:{root}/model.zip?vecnormalize={root}/vecnormalize.pkl"
    safe = load_policy(name, robot="walker2d", deterministic=True)
    trusted = load_policy(name + "&trust=1", robot="walker2d", deterministic=True)
    assert torch.equal(safe.actions(OBS, torch.zeros(32, 6)), trusted.actions(OBS, torch.zeros(32, 6)))
    assert all(torch.equal(safe.normalize[k], trusted.normalize[k]) for k in ("mean", "var"))
