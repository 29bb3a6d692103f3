"""PPO recipe, policy files and frozen observation statistics."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
import torch
from tensordict import TensorDict

from torchrl_abs.evaluation import Evaluator, evaluate_policy
from torchrl_abs.policies import (
    ObservationNormalizer,
    PolicySpec,
    actor_log_std,
    actor_normalizer,
    load_policy,
    make_actor,
    save_policy,
    shipped_policies,
)
from torchrl_abs.training import PPOConfig, ReturnScaler

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TINY = [
    "--robot",
    "walker2d",
    "--total-frames",
    "2048",
    "--num-worlds",
    "8",
    "--rollout-steps",
    "64",
    "--minibatch-size",
    "256",
    "--epochs",
    "2",
    "--eval-every",
    "2",
    "--eval-episodes",
    "2",
    "--final-eval-episodes",
    "2",
    "--max-episode-steps",
    "50",
    "--checkpoint-every",
    "1",
]


def _recipe():
    from torchrl_abs.cli import train as training

    return training


def _spec(obs_dim=17, act_dim=6):
    return PolicySpec(obs_dim=obs_dim, act_dim=act_dim, action_low=(-1.0,) * act_dim, action_high=(1.0,) * act_dim)


def test_normalizer_matches_numpy_over_batches():
    rng = np.random.default_rng(0)
    batches = [rng.normal(3.0, 2.0, size=(n, 5)) for n in (7, 100, 1, 33)]
    norm = ObservationNormalizer(5)
    for b in batches:
        norm.update(torch.as_tensor(b))
    allx = np.concatenate(batches)
    np.testing.assert_allclose(norm.loc.numpy(), allx.mean(0), rtol=1e-10)
    np.testing.assert_allclose(norm.var.numpy(), allx.var(0), rtol=1e-6)
    z = norm(torch.as_tensor(allx[:3], dtype=torch.float32))
    assert z.dtype == torch.float32
    np.testing.assert_allclose(z.numpy(), (allx[:3] - allx.mean(0)) / np.sqrt(allx.var(0) + 1e-8), rtol=1e-5)


def test_normalizer_mutes_features_that_were_constant_in_training(tmp_path):
    rng = np.random.default_rng(0)
    data = rng.normal(0.0, 1.0, size=(200, 4))
    data[:, 2] = 6.6162  # a body mass: the same in every training observation
    muted, plain = ObservationNormalizer(4, mute_constant=True), ObservationNormalizer(4)
    for n in (muted, plain):
        n.update(torch.as_tensor(data))
    probe = torch.as_tensor(data[:5].copy())
    probe[:, 2] *= 1.002  # the body 0.2% heavier
    z_muted, z_plain = muted(probe), plain(probe)
    assert (z_plain[:, 2].abs() == 10.0).all()  # 10^4 stds away, clipped: what the policy saw before
    assert (z_muted[:, 2] == 0.0).all()
    torch.testing.assert_close(z_muted[:, [0, 1, 3]], z_plain[:, [0, 1, 3]], rtol=0, atol=0)
    # the flag travels in the policy file; files written before it load with it off
    spec = PolicySpec(4, 2, (-1.0,) * 2, (1.0,) * 2, mute_constant_obs=True)
    actor = make_actor(spec)
    actor_normalizer(actor).update(torch.as_tensor(data))
    path = save_policy(tmp_path / "m.pt", actor, spec, robot="tiny-test-robot")  # not registered: sizes unchecked
    assert load_policy(path).policy_spec.mute_constant_obs and actor_normalizer(load_policy(path)).mute_constant
    payload = torch.load(path, weights_only=True)
    del payload["spec"]["mute_constant_obs"]
    torch.save(payload, tmp_path / "old.pt")
    assert not actor_normalizer(load_policy(tmp_path / "old.pt")).mute_constant


def test_return_scaler_matches_a_plain_loop():
    rng = np.random.default_rng(1)
    r, d = rng.normal(size=(3, 20)), rng.random((3, 20)) < 0.1
    scaler = ReturnScaler(3, 0.9)
    out = scaler(torch.as_tensor(r), torch.as_tensor(d)).numpy()
    rets, ret = [], np.zeros(3)
    for t in range(20):
        ret = ret * 0.9 + r[:, t]
        rets.append(ret.copy())
        ret = ret * (1 - d[:, t])
    var = np.var(np.stack(rets, 1))
    expected_var = (1e-4 * 1.0 + 60 * var + np.mean(rets) ** 2 * 1e-4 * 60 / (60 + 1e-4)) / (60 + 1e-4)
    np.testing.assert_allclose(out, r / np.sqrt(expected_var + 1e-8), rtol=1e-9)


def test_save_load_round_trip_gives_identical_actions(tmp_path):
    spec = _spec()
    actor = make_actor(spec)
    actor_normalizer(actor).update(torch.randn(100, 17) * 3 + 1)
    path = save_policy(tmp_path / "p.pt", actor, spec, robot="walker2d", config={"lr": 1e-3}, results={"r": 1.0})
    obs = torch.randn(32, 17)
    for deterministic in (True, False):
        loaded = load_policy(path, deterministic=deterministic)
        reference = make_actor(spec, deterministic=deterministic)
        reference.load_state_dict(actor.state_dict())
        torch.manual_seed(3)
        a = reference(TensorDict({"observation": obs}, [32]))["action"]
        torch.manual_seed(3)
        b = loaded(TensorDict({"observation": obs}, [32]))["action"]
        torch.testing.assert_close(a, b, rtol=0, atol=0)
        assert a.abs().max() <= 1.0
    assert loaded.robot == "walker2d" and loaded.config == {"lr": 1e-3} and loaded.results == {"r": 1.0}
    raw = loaded(TensorDict({"observation": obs.double()}, [32]))["action"]  # Gymnasium's float64
    assert raw.dtype == torch.float32 and raw.shape == (32, 6)
    np.testing.assert_array_equal(actor_normalizer(loaded).loc.numpy(), actor_normalizer(actor).loc.numpy())


def test_evaluation_leaves_the_statistics_frozen():
    spec = _spec()
    actor = make_actor(spec)
    norm = actor_normalizer(actor)
    norm.update(torch.randn(50, 17))
    before = {k: v.clone() for k, v in norm.state_dict().items()}
    evaluator = Evaluator("walker2d", actor, num_worlds=4, max_episode_steps=30)
    result = evaluate_policy(evaluator, episodes=6, seed=0)
    assert result["episodes"] == 6 and 1 <= result["length_mean"] <= 30
    for k, v in norm.state_dict().items():
        torch.testing.assert_close(v, before[k], rtol=0, atol=0)


def test_bad_policy_files_are_rejected(tmp_path):
    with pytest.raises(ValueError, match="no such file"):
        load_policy(tmp_path / "missing.pt")
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a checkpoint")
    with pytest.raises(ValueError, match="corrupt"):
        load_policy(bad)
    other = tmp_path / "other.pt"
    torch.save({"weights": torch.zeros(3)}, other)
    with pytest.raises(ValueError, match="not a torchrl-abs policy"):
        load_policy(other)
    spec = _spec()
    path = save_policy(tmp_path / "p.pt", make_actor(spec), spec, robot="walker2d")
    with pytest.raises(ValueError, match="for robot 'walker2d', not 'ant'"):
        load_policy(path, robot="ant")
    payload = torch.load(path, weights_only=True)
    payload["spec"]["hidden"] = [32, 32]
    torch.save(payload, tmp_path / "mismatch.pt")
    with pytest.raises(ValueError, match="does not match its architecture"):
        load_policy(tmp_path / "mismatch.pt")


@pytest.mark.slow  # minutes of the fast tier (#48): CI runs it in the slow tier
def test_recipe_runs_end_to_end_and_resumes(tmp_path):
    recipe = _recipe()
    out = str(tmp_path / "run")
    assert recipe.main([*TINY, "--out", out]) == 0
    for name in ("config.json", "checkpoint.pt", "history.csv", "curve.png", "policy.pt", "results.json"):
        assert os.path.isfile(os.path.join(out, name)), name
    policy = load_policy(os.path.join(out, "policy.pt"), robot="walker2d")
    assert policy.results["frames"] == 2048 and policy.config["env"]["num_worlds"] == 8
    with open(os.path.join(out, "config.json")) as f:
        assert json.load(f)["robot"] == "walker2d"
    # the same folder again without --resume is refused; with --resume it extends the run
    assert recipe.main([*TINY, "--out", out]) == 2
    assert recipe.main(["--out", out, "--resume", "--total-frames", "3072"]) == 0
    assert load_policy(os.path.join(out, "policy.pt")).results["frames"] == 3072
    ckpt = torch.load(os.path.join(out, "checkpoint.pt"), weights_only=True)
    assert [row["iteration"] for row in ckpt["history"]] == [1, 2, 3, 4, 5, 6]


@pytest.mark.slow  # minutes of the fast tier (#48): CI runs it in the slow tier
def test_log_std_cap_is_annealed_and_holds_after_every_update(tmp_path):
    cfg = PPOConfig.from_flat(total_frames=4096, num_worlds=8, rollout_steps=64, minibatch_size=256, final_log_std=-2.0)
    assert cfg.iterations == 8
    assert cfg.log_std_bound(0) == cfg.ppo.init_log_std == -0.5
    assert cfg.log_std_bound(4) == pytest.approx(-1.25) and cfg.log_std_bound(8) == cfg.log_std_bound(99) == -2.0
    assert PPOConfig().log_std_bound(3) is None
    recipe = _recipe()
    out = str(tmp_path / "capped")
    # 8 iterations of 512 frames; a free log std would stay near -0.5 this early, so the cap
    # sets it: -0.5 - 1.5 * k / 8 after iteration k, -2.0 at the end
    assert recipe.main([*TINY, "--total-frames", "4096", "--final-log-std", "-2.0", "--out", out]) == 0
    ckpt = torch.load(os.path.join(out, "checkpoint.pt"), weights_only=True)
    (log_std,) = [v for k, v in ckpt["actor"].items() if k.endswith("log_std")]
    assert (log_std <= -2.0 + 1e-6).all()
    assert [round(row["train/log_std"], 4) for row in ckpt["history"]][:2] == [-0.5 - 1.5 / 8, -0.5 - 3.0 / 8]


@pytest.mark.slow  # minutes of the fast tier (#48): CI runs it in the slow tier
def test_resume_lowers_the_cap_of_a_finished_run_and_records_it(tmp_path):
    """``--resume --final-log-std X`` on a finished run: no more updates, the cap projects the
    log std at once, the policy file is rewritten and its results say what changed when."""
    recipe = _recipe()
    out = str(tmp_path / "run")
    assert recipe.main([*TINY, "--out", out]) == 0
    before = load_policy(os.path.join(out, "policy.pt"))
    assert before.results["resumes"] == []
    assert (actor_log_std(before) > -1.0).all()  # free log std, two iterations from -0.5
    assert recipe.main(["--out", out, "--resume", "--final-log-std", "-3.0"]) == 0
    after = load_policy(os.path.join(out, "policy.pt"))
    torch.testing.assert_close(actor_log_std(after), torch.full_like(actor_log_std(before), -3.0))
    assert after.results["resumes"] == [{"iteration": 4, "setting": "final_log_std", "from": None, "to": -3.0}]
    assert after.results["iterations"] == before.results["iterations"] == 4
    mean_weights = {k: v for k, v in after.state_dict().items() if "log_std" not in k}
    for k, v in mean_weights.items():  # only the noise changed
        torch.testing.assert_close(v, before.state_dict()[k], msg=k)
    ckpt = torch.load(os.path.join(out, "checkpoint.pt"), weights_only=True)
    assert len(ckpt["history"]) == 4 and ckpt["changes"] == after.results["resumes"]
    # a resumed run that changes nothing records nothing
    assert recipe.main(["--out", out, "--resume", "--final-log-std", "-3.0"]) == 0
    assert load_policy(os.path.join(out, "policy.pt")).results["resumes"] == after.results["resumes"]


@pytest.mark.parametrize(
    ("env", "workers"), [("serial", 1), ("serial", 2), pytest.param("parallel", 2, marks=pytest.mark.slow)]
)
@pytest.mark.slow  # minutes of the fast tier (#48): CI runs it in the slow tier
def test_recipe_trains_on_torchrl_serial_and_parallel_envs(tmp_path, env, workers):
    recipe = _recipe()
    out = str(tmp_path / env)
    argv = ["--env", env, "--num-worlds", str(workers), "--rollout-steps", "256", "--total-frames", "1024"]
    assert recipe.main([*TINY, *argv, "--out", out]) == 0
    policy = load_policy(os.path.join(out, "policy.pt"), robot="walker2d")
    assert policy.config["env"]["kind"] == env and policy.results["frames"] == 1024
    ckpt = torch.load(os.path.join(out, "checkpoint.pt"), weights_only=True)
    assert len(ckpt["history"]) == 1024 // (workers * 256)
    assert any("train/episode_return" in row for row in ckpt["history"])  # 50-step episodes ended


def test_the_env_name_before_0_2_reads_as_one_serial_world():
    """A config written when one GymEnv was env 'gym' (and num_worlds was ignored) resumes as it ran."""
    cfg = PPOConfig.from_flat(robot="walker2d", env="gym", num_worlds=8, minibatch_size=64).validate()
    assert (cfg.env.kind, cfg.env.num_worlds, cfg.frames_per_batch) == ("serial", 1, cfg.ppo.rollout_steps)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--robot", "quadcopter"], "robot must be one of"),
        (["--env", "envpool"], "argument --env: invalid choice: 'envpool'"),
        (["--robot", "dmc-walker", "--env", "serial"], "trains with env 'batched'"),
        (["--preset", "fast"], "argument --preset: invalid choice: 'fast'"),
        (["--num-worlds", "2", "--rollout-steps", "8", "--minibatch-size", "64"], "minibatch_size"),
        (["--lr", "2"], "lr must be in"),
        (["--final-log-std", "-9"], "final_log_std must be in"),
        (["--logger", "neptune"], "argument --logger: invalid choice: 'neptune'"),
        (["--seed", "-3"], "seed must be an integer in [0,"),
    ],
)
def test_bad_arguments_are_rejected(argv, message, capsys, tmp_path):
    assert _recipe().main([*argv, "--out", str(tmp_path / "x")]) == 2
    assert message in capsys.readouterr().err
    assert not os.path.exists(tmp_path / "x")


def test_resume_refuses_settings_it_cannot_change(tmp_path, capsys):
    assert _recipe().main(["--out", str(tmp_path / "x"), "--resume", "--lr", "0.1"]) == 2
    assert "may change only --total-frames, --final-log-std, not --lr" in capsys.readouterr().err


def test_resume_without_checkpoint_is_rejected(tmp_path, capsys):
    assert _recipe().main(["--out", str(tmp_path / "none"), "--resume"]) == 2
    assert "not a resumable ppo run" in capsys.readouterr().err


def test_training_refuses_a_folder_that_is_not_its_own(tmp_path, capsys):
    attack = tmp_path / "attack"
    attack.mkdir()
    (attack / "config.json").write_text("{}")
    (attack / "state.pt").write_bytes(b"x")
    assert _recipe().main([*TINY, "--out", str(attack)]) == 2
    assert "holds an attack run, not a ppo run" in capsys.readouterr().err
    assert sorted(os.listdir(attack)) == ["config.json", "state.pt"]


@pytest.mark.slow  # a real SIGINT to a training subprocess; the fast tier resumes in-process (test_training_fixes)
@pytest.mark.parametrize("env", ["batched", "parallel"])
def test_ctrl_c_saves_a_checkpoint_and_prints_the_resume_command(tmp_path, env):
    """Ctrl-C as a terminal sends it: SIGINT to the whole process group (ParallelEnv workers included)."""
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "run"
    argv = [*TINY, "--total-frames", "200000", "--checkpoint-every", "1000", "--out", str(out), "--env", env]
    if env == "parallel":
        argv += ["--num-worlds", "2", "--rollout-steps", "128"]
    proc = subprocess.Popen(
        [sys.executable, os.path.join(ROOT, "recipes", "ppo_train.py"), *argv],
        env={**os.environ, "PYTHONPATH": ROOT},
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # its own process group, as a terminal's foreground job
    )
    # once training runs (its first checkpoint written): while ParallelEnv's workers start, the run
    # ignores Ctrl-C, so that a worker still importing torch does not print its own traceback
    deadline = time.time() + 240
    while time.time() < deadline and not (out / "checkpoint.pt").exists():
        time.sleep(0.2)
    time.sleep(1.0)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err[-2000:]
    assert "--resume" in err and "Traceback" not in err
    state = torch.load(out / "checkpoint.pt", weights_only=True)
    assert state["iteration"] >= 1


def test_paper_preset_has_the_paper_values():
    from torchrl_abs.cli.train import config_from_args, make_parser

    cfg = config_from_args(make_parser().parse_args(["--robot", "ant", "--preset", "paper"]))
    assert (cfg.ppo.lr, cfg.ppo.epochs, cfg.ppo.clip_epsilon, cfg.ppo.minibatch_size, cfg.frames_per_batch) == (
        3e-5,
        10,
        0.1,
        256,
        2048,
    )
    assert isinstance(PPOConfig().validate(), PPOConfig)


@pytest.mark.slow
def test_short_training_improves_walker2d(tmp_path):
    recipe = _recipe()
    out = str(tmp_path / "run")
    argv = ["--robot", "walker2d", "--total-frames", "600000", "--num-worlds", "64", "--rollout-steps", "128"]
    argv += ["--minibatch-size", "2048", "--eval-every", "1000", "--final-eval-episodes", "16", "--out", out]
    assert recipe.main(argv) == 0
    ckpt = torch.load(os.path.join(out, "checkpoint.pt"), weights_only=True)
    early = np.mean([r["train/episode_return"] for r in ckpt["history"][:3] if "train/episode_return" in r])
    final = load_policy(os.path.join(out, "policy.pt")).results["return_mean"]
    assert final > early + 200, (early, final)


SHIPPED = [
    ("walker2d", "Walker2d-v5", 6),
    ("ant", "Ant-v5", 8),
    ("humanoid", "Humanoid-v5", 17),
    ("hopper", "Hopper-v5", 3),
]


@pytest.mark.parametrize(("robot", "gym_id", "act_dim"), SHIPPED)
def test_shipped_policy_walks_in_gymnasiums_own_env(robot, gym_id, act_dim):
    import gymnasium

    from torchrl_abs import load_policy as top_level_load_policy

    if robot not in shipped_policies():
        pytest.skip(f"no shipped {robot} policy")
    policy = top_level_load_policy(robot)
    assert policy.robot == robot and policy.results["episodes"] == 50
    env = gymnasium.make(gym_id)
    obs, _ = env.reset(seed=0)
    torch.manual_seed(0)  # the policy samples its actions: the same ones every run
    total, x0 = 0.0, env.unwrapped.data.qpos[0]
    high = float(env.action_space.high[0])
    for _ in range(200):  # raw Gymnasium observations in, bounded actions out
        action = policy(TensorDict({"observation": torch.as_tensor(obs)}, []))["action"]
        assert action.shape == (act_dim,) and action.abs().max() <= high
        obs, reward, terminated, _, _ = env.step(action.numpy())
        total += reward
        if terminated:
            break
    x1 = env.unwrapped.data.qpos[0]
    env.close()
    assert total > 300 and x1 - x0 > 1.0, (total, x1 - x0)  # it moved forward, not only survived
